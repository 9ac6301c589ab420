"""Beyond the paper: the cylinder in a walled channel, the benchmark of Schaefer & Turek (1996).

Channel 22 D x 4.1 D, no-slip walls, parabolic inflow of mean U, the cylinder centre 2 D downstream of the
inlet and 0.05 D below the centre line; Re = U D / nu on the mean inflow velocity. Re 20 is their steady case
2D-1 (drag, lift, and the pressure difference between the front and back points of the cylinder, probes at
(-0.5 D, 0) and (+0.5 D, 0) from the centre), at h/dx 1.1 and 1.3, from a packed start, each run until both Cd
and the pressure difference are steady; Re 100 their periodic case 2D-2 (St, the drag's and lift's
amplitudes). The modern scheme (Adami walls, characteristic open boundaries, delta-SPH, kick-drift-kick, the
delta+-SPH shift, no background pressure): the
paper's buffers and fixed-particle walls did not hold plane Poiseuille flow in this channel (density error past
1 by t* 10, tests/test_channel.py). A ladder of D/dx for each Re; reference values in
sphstudy/data/channel_reference.csv.
quick: D/dx 10, 15, 20, t_end 80 (Re 20) and 60 (Re 100, no steady stop before t* 30).  paper fidelity: D/dx 20, 30, 40.
"""
from sphstudy.schemes import BUNDLES
from sphstudy.studies import Study

PROBES = [[-0.5, 0.0], [0.5, 0.0]]
BASE = dict(scene="channel", kernel="quintic", alpha=1.1, viscosity="morris", eos="background",
            lam=10.0, probes=PROBES, **{k: v for k, v in BUNDLES["modern"].items() if k != "numerics"},
            numerics=dict(BUNDLES["modern"]["numerics"]), re=20.0, resolution=20, t_end=40.0)
# Re 100: shedding settles after t* 20-30; the steady rule may not stop the run before t* 30 (with the lift
# still irregular, the mean rule alone would).  Re 20 also at h/dx 1.3: at h/dx 1.1 the front-back pressure
# difference does not settle along the ladder (docs/channel.md)
# Re 20 starts packed (numerics.fluid_start=relaxed): on the lattice the particles next to the rear point start
# differently at odd and even D/dx and stay in the recirculation bubble, and the pressure difference follows
# the parity of D/dx (docs/channel.md); and dp is part of its answer, so the steady rule waits for it too: it
# settles 20-30 t* after Cd does (D/dx 15, h/dx 1.3: 3.73, 3.54, 3.28, 3.12 over t* 10-14, 18-22, 26-30, 34-38)
PACKED = dict(numerics=dict(BASE["numerics"], fluid_start="relaxed"), steady=dict(dp_probes=True))
CASES = [dict(re=20.0, t_end=80.0, **PACKED), dict(re=20.0, t_end=80.0, alpha=1.3, **PACKED),
         dict(re=100.0, t_end=60.0, steady=dict(t_min=30.0))]

STUDY = Study(
    name="channel", section="beyond", title="Cylinder in a channel (Schaefer & Turek 1996)", parameter="resolution",
    base=BASE,
    sweeps=({"case": CASES, "resolution": [20, 30, 40]},),
    quick_sweeps=({"case": CASES, "resolution": [10, 15, 20]},),
    ci_sweeps=({"re": [20.0, 100.0], "resolution": [8]},),
)
