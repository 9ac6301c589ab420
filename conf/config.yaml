# The default run of `python -m sphstudy` (a small cylinder case) and the keys a sweep sets:
#   python -m sphstudy re=40 resolution=20
#   python -m sphstudy -m kernel=cubic,wendland,quintic
#   python -m sphstudy -m re=20,40,60 resolution=20,30 hydra/launcher=dask
# Schema and validation: sphstudy/config.py (RunConfig; registered as `sphstudy_schema` by
# sphstudy/cli.py), so a bad value or type fails before any compute.  The values below are the
# schema defaults, listed so this file shows every top-level knob (tests/test_cli_errors.py checks they agree).
defaults:
  - sphstudy_schema
  # kernel / viscosity / eos are config groups generated from sphstudy.registry (one file per
  # name, each sets the top-level key): `kernel=cubic` works as typed
  - kernel: quintic        # quadratic, cubic, wendland, quintic
  - viscosity: morris      # morris, shao_lo, takeda, incompressible
  - eos: background        # ideal_gas, linear, background
  - _self_                 # this file's values, before the scheme so that a bundle can set beta
  # the scheme bundle (sphstudy.schemes): paper | modern; it sets wall, open_boundary, density, integrator,
  # start, regularisation and beta (plain top-level keys, each overridable after it: scheme=modern wall=paper)
  - scheme: paper
  - override hydra/job_logging: stdout   # no log files; run.nc holds the resolved config

alpha: 1.1          # h / dx
beta: 0.07          # P0 / (Cs^2 rho0), background pressure (scheme=modern sets 0)
lam: 10.0           # Cs / U
domain: square      # square | rectangle (width = side / 2)
side: 8.0           # domain length L in D
shift: 0.0          # upstream shift of the cylinder in D
resolution: 12      # D / dx
re: 20.0            # Reynolds number U D / nu
t_end: 30.0         # t* = t U / D at the end (runs stop earlier once Cd is steady)
backend: numba
scene: stream       # stream (the paper's, laterally periodic) | channel (walls above and below: channel.*)
probes: []          # points [x, y] in D from the cylinder centre: pressure and velocity series, e.g. [[-0.5,0],[0.5,0]]

# numerics / steady / limits / channel / refinement: nested groups whose defaults live in the schema only (sphstudy/schema.py:
# Numerics, Steady, Limits, Channel, Refinement), so they cannot drift; set them with dotted keys, e.g.
#   numerics.euler_period=30 numerics.checkpoint_every_s=10 steady.enabled=false limits.max_density_error=0.1
# `python -m sphstudy --cfg job` prints every resolved value.  numerics.checkpoint_every_s is not part of the hash.

output: results     # run folders: <output>/runs/<hash>/ (use an absolute path on a cluster)
progress: true      # tqdm bar per run (only when stderr is a terminal)

hydra:
  callbacks:
    preflight:                     # validates every job before anything is written (sphstudy/preflight.py)
      _target_: sphstudy.preflight.Preflight
    progress:                      # a sweep's jobs done / total with an ETA (sphstudy/progress.py)
      _target_: sphstudy.progress.SweepProgress
  job:
    name: sphstudy
    chdir: false
  run:
    dir: ${output}                 # nothing of Hydra's is written there (output_subdir: null)
  sweep:
    dir: ${output}/sweeps/${now:%Y-%m-%d_%H-%M-%S}   # holds multirun.yaml, the record of a sweep
    subdir: .
  output_subdir: null
