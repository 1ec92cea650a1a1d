"""The Newmark driver's kernel (docs/model.md §5.4)."""
