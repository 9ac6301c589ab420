"""Field snapshots for ParaView: the VTK files of a run read back with its fields, and the vorticity of a
rigid rotation (2 Omega) and of a uniform stream (0) from the SPH velocity gradient."""
import numpy as np
import pytest

from sphstudy import cli, export
from sphstudy.solver.fields import vorticity


def test_vorticity_of_a_rigid_rotation_and_a_uniform_stream():
    dx = 0.02
    g = (np.arange(50) + 0.5) * dx
    gx, gy = np.meshgrid(g, g, indexing="ij")
    pos = np.c_[gx.ravel(), gy.ravel()]
    rho, mass = np.ones(len(pos)), np.full(len(pos), dx * dx)
    omega = 0.8
    centred = pos - 0.5
    rotation = np.c_[-omega * centred[:, 1], omega * centred[:, 0]]
    inside = np.all(np.abs(centred) < 0.4, axis=1)
    w = vorticity(pos, rotation, rho, mass, 3, 1.1 * dx, 3.3 * dx)
    np.testing.assert_allclose(w[inside], 2 * omega, rtol=0.01)
    w0 = vorticity(pos, np.tile([1.0, 0.0], (len(pos), 1)), rho, mass, 3, 1.1 * dx, 3.3 * dx)
    assert np.abs(w0).max() < 1e-12


def test_vtk_files_read_back_with_every_field(tmp_path):
    meshio = pytest.importorskip("meshio")
    info = cli.execute({"resolution": 8, "side": 5.0, "t_end": 0.3, "output": str(tmp_path), "progress": False,
                        "numerics": {"snapshot_times": [0.1]}}, label="vtk")
    run_dir = tmp_path / "runs" / info["hash"]
    assert export.main([str(run_dir), "--vtk", "--png"]) == 0
    pvd = (run_dir / "vtk" / "snapshots.pvd").read_text()
    files = sorted((run_dir / "vtk").glob("snapshot_*.vtu"))
    assert len(files) == 2 and all(f.name in pvd for f in files) and pvd.count("timestep=") == 2
    snapshots, case = export.snapshot_fields(run_dir)
    mesh = meshio.read(files[-1])
    last = snapshots[-1]
    assert mesh.points.shape == (len(last["points"]), 3)
    np.testing.assert_allclose(mesh.points[:, :2], last["points"])
    for name in ("velocity", "pressure", "density", "vorticity", "kind"):
        assert name in mesh.point_data
    np.testing.assert_allclose(mesh.point_data["velocity"][:, :2], last["velocity"])
    np.testing.assert_allclose(mesh.point_data["pressure"], last["pressure"])
    assert set(np.unique(mesh.point_data["kind"])) <= {0, 2, 3}
    assert (run_dir / "vorticity.png").stat().st_size > 10_000
    assert export.main([str(tmp_path), "--vtk"]) == 2  # no snapshots there: a clear error


def test_the_wake_length_is_where_the_centre_line_velocity_turns_positive():
    """A field with reversed flow up to 1.2 D behind the cylinder's rear, u = U tanh((x - x_end) / 0.3 D)."""
    from sphstudy.config import derive
    from sphstudy.export import wake_length

    case = derive({})
    xc, yc = case.center
    d = case.diameter
    xs = np.arange(xc - d, xc + 6 * d, case.dx)
    ys = np.arange(yc - d, yc + d, case.dx) + 0.5 * case.dx
    X, Y = np.meshgrid(xs, ys)
    keep = np.hypot(X - xc, Y - yc) > 0.5 * d
    points = np.c_[X[keep], Y[keep]]
    x_end = xc + 0.5 * d + 1.2 * d
    velocity = np.c_[case.velocity * np.tanh((points[:, 0] - x_end) / (0.3 * d)), np.zeros(len(points))]
    rho = np.full(len(points), case.rho0)
    mass = np.full(len(points), case.particle_mass)
    assert abs(wake_length(points, velocity, rho, mass, case) - 1.2) < 0.01
    assert wake_length(points, np.abs(velocity), rho, mass, case) == 0.0
