"""``warpcat view``: open recordings in the rerun viewer; several are merged and aligned on the
position_mm timeline."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from warpcat.errors import DesignError
from warpcat.viz.view import merge, open_viewer


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE.rrd")
    p.add_argument(
        "--variants",
        nargs="+",
        metavar="NAME",
        help="only these variants (their labels, e.g. 250_kmh, or FILESTEM_LABEL)",
    )
    p.add_argument("--out", metavar="FILE.rrd", help="write the merged recording here (default: a temporary file)")
    p.add_argument("--no-viewer", action="store_true", help="write the merged recording only")


def run(args) -> int:
    if len(args.files) == 1 and not args.variants and not args.out:
        if not Path(args.files[0]).is_file():
            raise DesignError("FILE", args.files[0], "must be an existing .rrd recording")
        open_viewer(args.files[0]).wait()
        return 0
    out = args.out
    if out is None:
        out = tempfile.mkstemp(suffix=".rrd", prefix="warpcat-view-")[1]
    names = merge(args.files, out, args.variants)
    print(f"wrote {out}: {', '.join(names)} aligned on the position_mm timeline", file=sys.stderr)
    if not args.no_viewer:
        open_viewer(out).wait()
    return 0
