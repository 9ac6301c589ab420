"""Every kernel of backend=cuda compiles for an H100 (compute capability 9.0), with the argument types the
backend launches it with, on a machine without a GPU.

The simulator (tests/test_cuda.py) runs the kernels as Python, so it cannot tell whether numba-cuda can type
and compile them.  Here a few steps of both schemes run in the simulator while every launch records its
kernel and argument types; a fresh interpreter without the simulator then compiles each to PTX with NVVM
(pip packages nvidia-nvvm and nvidia-cuda-nvrtc, in the test extras).  Only the device query of numba-cuda is
replaced, by a device of compute capability 9.0: nothing is launched.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from sphstudy.config import derive
from sphstudy.run import cylinder_run
from sphstudy.schemes import BUNDLES

SMALL = {"re": 20.0, "resolution": 4, "side": 3.6, "kernel": "wendland"}
MODERN = {**{k: v for k, v in BUNDLES["modern"].items() if k != "numerics"},
          "numerics": dict(BUNDLES["modern"]["numerics"])}


def _type_name(value) -> str:
    """numba's signature string of a launch argument."""
    data = getattr(value, "_ary", value)  # the simulator's device array wraps a numpy array
    if isinstance(data, np.ndarray):
        return f"{data.dtype.name}[{', '.join(':' * data.ndim)}]"
    if isinstance(value, bool | np.bool_):
        return "boolean"
    if isinstance(value, int | np.integer):
        return "int64"
    if isinstance(value, float | np.floating):
        return "float64"
    raise TypeError(f"no signature for {type(value)}")


class _Recorder:
    def __init__(self, kernel, module: str, name: str, seen: dict):
        self.kernel, self.key, self.seen = kernel, f"{module}:{name}", seen

    def __getitem__(self, config):
        launch = self.kernel[config]

        def call(*args):
            sig = f"void({', '.join(_type_name(a) for a in args)})"
            self.seen.setdefault(self.key, set()).add(sig)
            return launch(*args)

        return call


@pytest.fixture
def launches(monkeypatch):
    from numba.cuda.simulator.kernel import FakeCUDAKernel

    import sphstudy.solver.cuda.backend as backend
    import sphstudy.solver.cuda.cells as cells

    seen: dict = {}
    for module in (backend, cells):
        for name, obj in list(vars(module).items()):
            if isinstance(obj, FakeCUDAKernel) and not obj._device:
                home = sys.modules[obj.fn.__module__].__name__
                monkeypatch.setattr(module, name, _Recorder(obj, home, obj.fn.__name__, seen))
    return seen


COMPILE = textwrap.dedent("""
    import importlib, json, sys, types
    import numba.cuda.dispatcher as dispatcher
    dispatcher.get_current_device = lambda: types.SimpleNamespace(compute_capability=(9, 0))
    from numba import cuda
    failed = []
    for key, sigs in json.load(open(sys.argv[1])).items():
        module, name = key.split(":")
        fn = getattr(importlib.import_module(module), name).py_func
        for sig in sigs:
            try:
                cuda.compile_ptx(fn, sig, cc=(9, 0))
            except Exception as exc:
                failed.append(f"{key} {sig}: {type(exc).__name__}: {str(exc)[:2000]}")
    print("\\n".join(failed))
    sys.exit(1 if failed else 0)
""")


def _nvvm_present() -> bool:
    try:
        from cuda.pathfinder import load_nvidia_dynamic_lib

        load_nvidia_dynamic_lib("nvvm")
        load_nvidia_dynamic_lib("nvrtc")
        return True
    except Exception:  # noqa: BLE001 - any failure to find the libraries means no compiler here
        return False


@pytest.mark.skipif(not _nvvm_present(), reason="NVVM and NVRTC (pip install nvidia-nvvm nvidia-cuda-nvrtc) needed")
def test_every_kernel_compiles_for_an_h100(launches, tmp_path):
    for cfg in ({}, MODERN, {"numerics": {"body_density": "fluid_average", "precision": "float32"}}):
        run = cylinder_run(derive({**SMALL, **cfg, "backend": "cuda"}))
        for _ in range(11):  # past one summation filter of the paper scheme
            run.advance()
        run.backend.compact()
        run.backend.body_sums()
        run.backend.fluid_diagnostics(1.0, run.case.center, run.case.radius, 0.01)
        run.backend.probe_values(np.array([[1.0, 1.0]]))
    assert len(launches) >= 25
    path = tmp_path / "launches.json"
    path.write_text(json.dumps({k: sorted(v) for k, v in launches.items()}))
    env = {k: v for k, v in __import__("os").environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    done = subprocess.run([sys.executable, "-c", COMPILE, str(path)], capture_output=True, text=True, env=env,
                          timeout=900)
    assert done.returncode == 0, done.stdout[-5000:] + done.stderr[-5000:]
