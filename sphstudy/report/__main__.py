"""The command line, ``python -m sphstudy.report ARTEFACT [options]``: arguments checked (the overrides
against every study) before any compute, then ``build`` with one context."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..studies import FIDELITIES, load_studies
from . import __doc__ as package_doc
from .artefacts import build
from .context import ARTEFACTS, parse_override, with_overrides


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sphstudy.report", description=package_doc.split("\n\n")[0])
    ap.add_argument("artefact", help=f"one of {', '.join(ARTEFACTS)}, all")
    ap.add_argument("--fidelity", default="quick", help=f"one of {', '.join(FIDELITIES)}")
    ap.add_argument("--root", default="results", help="where run folders live (results/runs/<hash>)")
    ap.add_argument("--out", default=None, help="where artefacts go (default ROOT/report/FIDELITY)")
    ap.add_argument("--studies", default=None,
                    help="pareto only: comma-separated studies to include (default: all eight stages)")
    ap.add_argument("--no-run", action="store_true",
                    help="build from the finished runs only (list the missing ones) instead of running them")
    ap.add_argument("--reference", default=None, metavar="CSV",
                    help="pareto: the reference Cd of each geometry (columns re, domain, side, shift, cd[, source]); "
                         "default: the Richardson limit of each geometry's finest ladder")
    ap.add_argument("--publish", default=None, metavar="DOCS",
                    help="with 'all': both schemes' artefacts as DOCS/results.md and DOCS/figures/ (stamped with the "
                         "commit, machine, threads and date)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a parameter in every case, e.g. --set numerics.force_sampling=instant")
    args = ap.parse_args(argv)
    if args.reference is not None and not Path(args.reference).is_file():
        print(f"sphstudy.report: --reference {args.reference!r} is not a file", file=sys.stderr)
        return 2
    try:
        overrides = {}
        for text in args.set:
            overrides = with_overrides(overrides, parse_override(text))
        from ..config import validate

        for study in load_studies().values():  # a bad override fails here, before any compute
            for cfg in study.cases(args.fidelity if args.fidelity in FIDELITIES else "ci")[:1]:
                validate(with_overrides(cfg, overrides))
    except ValueError as exc:
        print(f"sphstudy.report: {exc}", file=sys.stderr)
        return 2
    studies = args.studies.split(",") if args.studies else None
    known = load_studies()
    for name in studies or []:
        if name not in known:
            print(f"sphstudy.report: --studies {name!r} is not known; allowed: {', '.join(known)}", file=sys.stderr)
            return 2
    if args.publish is not None:
        if args.artefact != "all" or args.set:
            print("sphstudy.report: --publish builds 'all' under both schemes; give 'all' and no --set",
                  file=sys.stderr)
            return 2
        from .publish import publish

        print(f"sphstudy.report: {publish(Path(args.root), args.fidelity, Path(args.publish), not args.no_run)}")
        return 0
    try:
        build(args.artefact, args.fidelity, Path(args.root), args.out, studies=studies, run_missing=not args.no_run,
              overrides=overrides, reference_file=args.reference)
    except ValueError as exc:
        print(f"sphstudy.report: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
