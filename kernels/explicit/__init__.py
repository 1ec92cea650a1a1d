"""The explicit central-difference driver's kernel (docs/model.md §5.4)."""
