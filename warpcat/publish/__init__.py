"""Results files (the figures, how they were obtained) and their Markdown tables. A leaf of the
package: it imports only warpcat's version, errors and its own modules; which study renders
which block is the command layer's table (warpcat.cli.blocks)."""
