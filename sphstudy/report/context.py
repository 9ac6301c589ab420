"""The runs one report invocation reads: which studies each artefact needs, the ``--set`` overrides,
running the missing cases, and the study collected from the run folders once and shared by every artefact."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..studies import case_key, load_studies

ARTEFACTS = ("table1", "table2", "table3", "fig1", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10",
             "fig11", "fig12", "pareto", "stability", "boundary", "table1_convergence", "ablation", "channel",
             "channel_dual")
#: the study of each Cd-history figure (paper Figs. 4-10 and the two studies beyond the paper)
FIGURE_STUDY = {"fig4": "kernel", "fig5": "alpha", "fig6": "viscosity", "fig7": "beta", "fig8": "lam",
                "fig9": "domain", "fig10": "resolution", "boundary": "boundary", "ablation": "ablation"}
#: the ablation's studies, and the case each stands for
ABLATION_CASES = {"ablation": "base case", "ablation_channel": "2D-1"}
#: the studies each artefact is built from
ARTEFACT_STUDIES = {**{k: [v] for k, v in FIGURE_STUDY.items()},
                    "table1": ["viscosity"], "table1_convergence": ["viscosity_resolution"], "table2": ["domain"],
                    "table3": ["reynolds"], "fig1": [],
                    "fig11": ["reynolds"], "fig12": ["reynolds"], "stability": ["stability"],
                    "pareto": ["kernel", "alpha", "viscosity", "beta", "lam", "domain", "resolution", "reynolds",
                               "boundary", "ablation", "refinement"],
                    "ablation": list(ABLATION_CASES), "channel": ["channel"],
                    "channel_dual": ["channel_dual"]}


def parse_override(text: str) -> dict:
    """'numerics.force_sampling=instant' -> {'numerics': {'force_sampling': 'instant'}} (the value read
    as YAML, so numbers and booleans keep their type); 'scheme=modern' -> {'scheme': 'modern'}, which
    ``apply_overrides`` spreads into the bundle's slot values and settings (sphstudy.schemes.BUNDLES)."""
    import yaml

    from ..schemes import BUNDLES

    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ValueError(f"--set {text!r} is not KEY=VALUE")
    if key.strip() == "scheme":
        if value.strip() not in BUNDLES:
            raise ValueError(f"--set scheme={value.strip()!r} is not known; allowed: {', '.join(BUNDLES)}")
        return {"scheme": value.strip()}
    out = parsed = {}
    *parents, leaf = key.strip().split(".")
    for name in parents:
        out[name] = {}
        out = out[name]
    out[leaf] = yaml.safe_load(value)
    return parsed


def with_overrides(cfg: dict, overrides: dict) -> dict:
    """``cfg`` with ``overrides`` merged in, nested groups merged key by key."""
    merged = dict(cfg)
    for key, value in overrides.items():
        if isinstance(value, dict):
            merged[key] = with_overrides(dict(merged.get(key) or {}), value)
        else:
            merged[key] = value
    return merged


def apply_overrides(cfg: dict, overrides: dict, keep=frozenset()) -> dict:
    """``cfg`` under the ``--set`` overrides: a ``scheme`` first, as its bundle's values (sphstudy.schemes.BUNDLES)
    except the parameters in ``keep`` (a study's swept ones: the beta study under ``scheme=modern`` still runs its
    betas, where the bundle's beta 0 would make them one run), then every other override, which wins over both."""
    from ..schemes import BUNDLES

    explicit = {k: v for k, v in overrides.items() if k != "scheme"}
    if "scheme" in overrides:
        bundle = BUNDLES[overrides["scheme"]]
        cfg = with_overrides(cfg, {k: (dict(v) if isinstance(v, dict) else v) for k, v in bundle.items()
                                   if v != {} and k not in keep})
    return with_overrides(cfg, explicit)


def case_hash(cfg: dict) -> str:
    """The run hash of one case (the name of its folder under ``ROOT/runs``)."""
    from .. import store
    from ..config import derive

    return store.config_hash(derive(cfg).config)


def is_finished(root: Path, digest: str) -> bool:
    """True when the run ``digest`` under ``root`` is complete and of this code's physics version."""
    from .. import store

    return store.is_current(store.run_dir(root, digest) / store.RUN_FILE)


def ensure_runs(cases: list[dict], root: Path, progress: bool = True) -> list[str]:
    """Run (or skip, when complete) every case; return their run hashes in order."""
    from ..job import execute

    hashes = []
    for i, cfg in enumerate(cases):
        digest = case_hash(cfg)
        hashes.append(digest)
        if is_finished(root, digest):
            continue
        execute(dict(cfg, output=str(root), progress=progress), label=f"{i + 1}/{len(cases)}")
    return hashes


@dataclass
class _Frame:
    ds: object
    df: object
    may_run: bool  # built with the missing cases allowed to run
    missing: bool  # some of its runs were not finished


@dataclass
class ReportContext:
    """What one invocation builds from and where it writes: the run folders under ``root``, the fidelity,
    the output folder, whether missing cases are run (False: ``--no-run``), the ``--set`` overrides applied
    to every case of every study (dotted keys reach nested groups, e.g. {"numerics": {"force_sampling":
    "instant"}}), and the Pareto chart's reference table (``--reference``: CSV with columns re, domain, side,
    shift, cd and optionally source; None: the Richardson limit of each geometry's finest ladder).

    The run folders are collected (``sphstudy.study.collect``) once and again only after missing cases ran; the
    summary frame of each list of studies is kept for the artefacts that share it."""

    root: Path
    fidelity: str
    out: Path
    run_missing: bool = True
    overrides: dict = field(default_factory=dict)
    reference_file: str | None = None
    _studies: dict | None = field(default=None, init=False, repr=False)
    _collected: object = field(default=None, init=False, repr=False)
    _frames: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        self.root, self.out = Path(self.root), Path(self.out)

    @property
    def studies(self) -> dict:
        """Every study of ``studies/*.py`` by name (``sphstudy.studies.load_studies``), loaded once."""
        if self._studies is None:
            self._studies = load_studies()
        return self._studies

    def cases(self, study_name: str) -> list[dict]:
        """The cases of one study at this fidelity, with the overrides applied; a case the overrides make
        invalid (``--set scheme=modern`` on a wall option of the paper's wall) is left out, and said so."""
        from ..config import ConfigError, validate

        out, seen = [], set()
        for case, swept in self.studies[study_name].swept_cases(self.fidelity):
            case = apply_overrides(case, self.overrides, swept)
            if case_key(case) in seen:
                continue
            seen.add(case_key(case))
            if self.overrides:
                try:
                    validate(case)
                except ConfigError as exc:
                    print(f"sphstudy.report: study {study_name} ({self.fidelity}): a case left out under the "
                          f"overrides: {exc}", flush=True)
                    continue
            out.append(case)
        return out

    def ladders(self, study_name: str) -> dict:
        """{Re: the sorted D/dx values} of a study's cases at this fidelity (the ladders Table 3 climbs)."""
        out = {}
        for case in self.cases(study_name):
            out.setdefault(float(case["re"]), set()).add(int(case["resolution"]))
        return {re: sorted(v) for re, v in out.items()}

    def collected(self):
        """The dataset of every complete run under ``root`` (None when there is none), collected once."""
        from .. import study as study_file

        if self._collected is None:
            self._collected = (study_file.collect(self.root)[0],)
        return self._collected[0]

    def forget(self):
        """Drop the collected dataset and every frame (runs were added under ``root``)."""
        self._collected = None
        self._frames.clear()

    def reference(self):
        """The ``--reference`` table as a DataFrame, or None."""
        if not self.reference_file:
            return None
        import pandas as pd

        return pd.read_csv(self.reference_file)

    def study_frame(self, study_names: list[str], run: bool | None = None):
        """(dataset, summary DataFrame) of the runs of the named studies, each row tagged with its study;
        the missing cases are run first where ``run`` (default: ``run_missing``) allows, and the ones still
        not finished are named.  The DataFrame is a copy the caller may change."""
        run = self.run_missing if run is None else run
        key = tuple(study_names)
        kept = self._frames.get(key)
        if kept is None or (run and kept.missing and not kept.may_run):
            kept = self._frames[key] = self._build_frame(study_names, run)
        return kept.ds, kept.df.copy()

    def _build_frame(self, study_names, run) -> _Frame:
        import pandas as pd

        wanted, any_missing = {}, False
        for name in study_names:
            cases = self.cases(name)
            hashes = [case_hash(c) for c in cases]
            if run and not all(is_finished(self.root, h) for h in hashes):
                ensure_runs(cases, self.root)
                self.forget()
            missing = [h for h in hashes if not is_finished(self.root, h)]
            if missing:
                any_missing = True
                print(f"sphstudy.report: study {name} ({self.fidelity}): {len(missing)} of {len(hashes)} runs not "
                      f"finished or stale (left out): {' '.join(missing)}", flush=True)
            for h in hashes:
                wanted.setdefault(h, name)
        ds = self.collected()
        if ds is not None and not any(str(r) in wanted for r in ds["run"].values):
            ds = None  # runs are there, but none of these studies'
        if ds is None:
            from ..config import SWEPT

            empty = pd.DataFrame(columns=[*SWEPT, "run", "study", "cd", "cd_viscous", "cd_pressure", "status"])
            return _Frame(None, empty, run, any_missing)
        ds, df = select_runs(ds, wanted)
        return _Frame(ds, df, run, any_missing)


def combined_frame(contexts, study_names: list[str]):
    """The summary frames of ``study_names`` under several contexts (one per scheme) as one, each run once:
    the Pareto chart ranks both schemes' runs against one reference per geometry."""
    import pandas as pd

    frames = [ctx.study_frame(study_names)[1] for ctx in contexts]
    present = [f for f in frames if len(f)]
    if len(present) < 2:
        return present[0] if present else frames[0]
    return pd.concat(present, ignore_index=True).drop_duplicates("run").reset_index(drop=True)


def select_runs(ds, wanted: dict):
    """(the runs of ``ds`` named in ``wanted`` that are not stale, their summary DataFrame with a ``study``
    column from ``wanted`` {run hash: study name} and the ``threads`` each ran on)."""
    from .. import study as study_file

    stale = set(ds["run"].values[ds["stale"].values == 1].tolist()) if "stale" in ds else set()
    keep = [r for r in ds["run"].values if str(r) in wanted and str(r) not in stale]
    ds = ds.sel(run=keep)
    df = study_file.summary(ds)
    df["study"] = [wanted[r] for r in df["run"]]
    df["threads"] = ds["threads"].values if "threads" in ds else 1
    return ds, df

