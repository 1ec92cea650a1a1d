"""``warpcat formfind-study``: the form-finding figures of the README."""

from __future__ import annotations

import argparse

from warpcat.cli import blocks, common, options
from warpcat.studies.formfind import formfind_study, render_gradient, render_linear, render_runs


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--design", metavar="FILE.toml")
    p.add_argument("--fd", action="store_true", help="add the finite-difference gradient run (minutes)")
    options.add_results_option(p)


def run(args) -> int:
    design, _ = common.load(args)
    data = formfind_study(design, fd=args.fd)
    blocks.save(args, "formfind", data)
    for render in (render_runs, render_gradient, render_linear):
        print(render(data))
        print()
    return 0
