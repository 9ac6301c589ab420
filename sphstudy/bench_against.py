"""``python -m sphstudy.bench --against REV``: the step of commit REV against the working tree's, timed in turns.

REV is checked out into a temporary git worktree; each round runs the bench of each tree once, in a fresh
process (``python -m sphstudy.bench ... --json --repeat 1``, its Numba cache next to its own sources), the two
trees' order alternating from round to round, so that a load on the machine slows both alike.  An untimed run of
each tree comes first: a fresh worktree has no Numba cache, and without it the first timed turn of the reference
tree read 30-50 times slower than its others.  Per row (kernel,
scheme, N, threads) it prints both trees' median rates and the ratio here / REV with its spread over the rounds.
A commit whose bench has no ``--schemes`` times its one (paper) step; only the paper rows compare then.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def repo_root() -> Path:
    """The git work tree this package lives in."""
    here = Path(__file__).resolve().parent
    out = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=here, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"sphstudy: error: --against needs a git checkout of sphstudy ({out.stderr.strip()})")
    return Path(out.stdout.strip())


def _bench_rows(tree: Path, args: list[str], has_schemes: bool) -> list[dict]:
    """One bench run of ``tree`` in a fresh process: its JSON rows."""
    cmd = [sys.executable, "-m", "sphstudy.bench", *args, "--json", "--repeat", "1", "--no-memory", "--no-startup"]
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run(cmd if has_schemes else own_options_dropped(cmd, {"--schemes": -1}), cwd=tree, env=env,
                         capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"sphstudy: error: the bench of {tree} failed:\n{out.stderr.strip()[-2000:]}")
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


#: options of the bench that --against sets itself (with the number of values each takes; -1: all up to the next
#: option)
OWN_OPTIONS = {"--against": 1, "--rounds": 1, "--repeat": 1, "--json": 0, "--no-memory": 0, "--no-startup": 0}


def own_options_dropped(argv: list[str], options: dict | None = None) -> list[str]:
    """``argv`` without ``options`` (name: values taken, as OWN_OPTIONS), by default those --against sets itself."""
    options = OWN_OPTIONS if options is None else options
    out, skip = [], 0
    for word in argv:
        if skip and not (skip < 0 and word.startswith("--")):
            skip -= 1
            continue
        skip = 0
        name = word.split("=", 1)[0]
        if name in options:
            skip = options[name] if "=" not in word else 0
            continue
        out.append(word)
    return out


def _key(row: dict) -> tuple:
    scheme = row.get("scheme", "paper") + ("/f32" if row.get("precision") == "float32" else "")
    if "scene" in row:  # a whole-step row (--scenes): its scene and refinement levels
        scheme += f"/{row['scene']}/L{row.get('levels', 1)}"
    return row["kernel"], scheme, row["N"], row["threads"]


def compare(rev: str, bench_args: list[str], rounds: int) -> int:
    """Time REV and the working tree in ``rounds`` alternating turns; print the table; return 0."""
    root = repo_root()
    with tempfile.TemporaryDirectory(prefix="sphstudy-against-") as tmp:
        tree = Path(tmp) / "tree"
        made = subprocess.run(["git", "worktree", "add", "--detach", str(tree), rev], cwd=root, capture_output=True,
                              text=True)
        if made.returncode != 0:
            raise SystemExit(f"sphstudy: error: --against {rev}: {made.stderr.strip()}")
        try:
            old_has_schemes = "--schemes" in (tree / "sphstudy" / "bench.py").read_text()
            rates: dict[tuple, dict[str, list[float]]] = {}
            turns = [("rev", tree, old_has_schemes), ("here", root, True)]
            for _name, where, has_schemes in turns:  # untimed: fills each tree's Numba cache (see the docstring)
                _bench_rows(where, bench_args, has_schemes)
            print("both trees compiled", file=sys.stderr, flush=True)
            for k in range(rounds):
                for name, where, has_schemes in (turns if k % 2 == 0 else turns[::-1]):
                    for row in _bench_rows(where, bench_args, has_schemes):
                        rates.setdefault(_key(row), {"rev": [], "here": []})[name].append(row["rate"])
                print(f"round {k + 1} of {rounds} done", file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=root, capture_output=True)
    print(f"{'kernel':<9} {'scheme':<30} {'N':>8} {'thr':>3} {rev[:10]:>12} {'here':>8} {'here/rev':>9} "
          f"{'spread':>13}   [M particle-steps/s, medians of {rounds} rounds]")
    for key, both in sorted(rates.items()):
        old, new = both["rev"], both["here"]
        if not old or not new:
            continue
        pairs = [n / o for n, o in zip(new, old, strict=False)]  # rounds one side did not finish are left out
        print(f"{key[0]:<9} {key[1]:<30} {key[2]:>8d} {key[3]:>3d} {statistics.median(old) / 1e6:>12.3f} "
              f"{statistics.median(new) / 1e6:>8.3f} {statistics.median(pairs):>9.3f} "
              f"{min(pairs):>6.3f}-{max(pairs):.3f}")
    return 0
