"""``warpcat design show``: a preset or a design file printed as TOML, with the sources of the
assumed values as comments."""

from __future__ import annotations

import argparse

from warpcat.design.io import design_to_toml, load_design
from warpcat.design.presets import ASSUMED_BY, PRESETS, preset
from warpcat.design.spans import LIST_PATHS, as_list
from warpcat.studies.assumptions import design_comments


def add_arguments(p: argparse.ArgumentParser) -> None:
    dsub = p.add_subparsers(dest="action", required=True)
    q = dsub.add_parser("show", help="print a preset or a design file as TOML")
    q.add_argument("name", nargs="?", choices=sorted(PRESETS))
    q.add_argument("--design", metavar="FILE.toml")
    q.add_argument(
        "--spans",
        action="store_true",
        help="write the line as its list of spans (catenary.spans and [[catenary.span_types]]); the same figures",
    )


def run(args) -> int:
    design = load_design(args.design) if args.design else preset(args.name or "en50318-2002")
    comments = {}
    if not args.design:
        name = args.name or "en50318-2002"
        if name == "en50318-2002":
            print(f"# warpcat design: preset {name}; values marked 'assumed' are documented in docs/model.md §3")
            print("\n".join(design_comments()))
        else:
            print(f"# warpcat design: preset {name}; every value assumed, its source beside it (docs/line-55m.md)")
        comments = dict(ASSUMED_BY.get(name, {}))
    if args.spans:
        shorthand = design.catenary.spans is None
        as_list(design.catenary)
        if shorthand:
            comments = {LIST_PATHS.get(k, k): v for k, v in comments.items()}
    print(design_to_toml(design, comments), end="")
    return 0
