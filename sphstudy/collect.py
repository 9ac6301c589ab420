"""``python -m sphstudy.collect DIR [-o OUT]``: every run.nc under DIR -> one study dataset.

The study dataset has dims ``run`` x ``sample`` (NaN padded), the swept parameters as coordinates
along ``run`` and the per-run scalars as variables along ``run``; it is written atomically
(default ``DIR/study.nc``).  Runs that are incomplete (no run file yet: running, killed, or not
started), corrupt (unreadable or without ``complete = 1``), unstable or stale (computed with another
``store.PHYSICS_VERSION``: kept in the study with ``stale = 1``; the next job recomputes them) are listed.
``--stale`` only lists the stale run files, one per line, and writes nothing.
Read it with ``sphstudy.open_study(path)``; ``sphstudy.summary(ds)`` gives one row per run.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import runfile, store
from . import study as study_file


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sphstudy.collect", description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="directory searched (recursively) for run folders, e.g. results/")
    ap.add_argument("-o", "--output", type=Path, default=None, help="study file (default DIR/study.nc)")
    ap.add_argument("--stale", action="store_true",
                    help=f"only list the run files of another physics version than {store.PHYSICS_VERSION} "
                         "(one path per line); write no study")
    args = ap.parse_args(argv)
    if not args.dir.is_dir():
        print(f"sphstudy.collect: error: {args.dir} is not a directory", file=sys.stderr)
        return 2
    if args.stale:
        for path in study_file.find_runs(args.dir)["complete"]:
            if store.physics_version(path) != store.PHYSICS_VERSION:
                print(path)
        return 0
    study, report = study_file.collect(args.dir)
    stale_what = f"physics version is not {store.PHYSICS_VERSION}: the next job recomputes it"
    for kind, what in (("incomplete", "no run file (running, killed or not started)"),
                       ("corrupt", "unreadable or incomplete run file (it will be redone)"),
                       ("unstable", "status unstable"), ("stale", stale_what)):
        for path in report[kind]:
            extra = ""
            if kind == "unstable":
                info = runfile.read_summary(path)
                extra = f": {info.get('reason')} at t* = {info.get('t_fail')}"
            elif kind == "stale":
                extra = f": version {store.physics_version(path)}"
            print(f"{kind}: {path} ({what}){extra}")
    if study is None:
        print(f"sphstudy.collect: error: no complete run file under {args.dir}", file=sys.stderr)
        return 1
    out = args.output or args.dir / study_file.STUDY_FILE
    study_file.write_study(study, out)
    print(f"collected {study.sizes['run']} runs ({len(report['unstable'])} unstable, {len(report['stale'])} stale, "
          f"{len(report['corrupt'])} corrupt, {len(report['incomplete'])} incomplete) into {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
