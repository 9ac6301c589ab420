"""The command line, ``python -m sphstudy.report ARTEFACT [options]``: arguments checked (the overrides
against the artefact's studies) before any compute, then ``build`` with one context."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..studies import FIDELITIES, load_studies
from . import __doc__ as package_doc
from .artefacts import build
from .context import ARTEFACT_STUDIES, ARTEFACTS, apply_overrides, parse_override, with_overrides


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
        check_overrides(args.artefact, args.fidelity, overrides, args.studies)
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


def check_overrides(artefact: str, fidelity: str, overrides: dict, studies: str | None = None) -> None:
    """Raise the error of the first case where the ``--set`` overrides fit no case of the studies ``artefact``
    reads (a bad value or key), before any compute; an override that rules out some cases only (three refinement
    levels on a rung too coarse to hold them) lets the report go on, which names the cases it leaves out."""
    from ..config import validate

    known = load_studies()
    if artefact == "all" or artefact not in ARTEFACT_STUDIES:
        names = list(known)
    else:
        names = studies.split(",") if artefact == "pareto" and studies else ARTEFACT_STUDIES[artefact]
    first = None
    level = fidelity if fidelity in FIDELITIES else "ci"
    for name in names:
        for cfg, swept in known[name].swept_cases(level) if name in known else []:
            try:
                validate(apply_overrides(cfg, overrides, swept))
                return
            except ValueError as exc:
                first = first or exc
    if first is not None:
        raise first


if __name__ == "__main__":
    sys.exit(main())
