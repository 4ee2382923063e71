"""Start-up paid once: an exported flight equals a traced one, user code is never kept across
processes, the reference's jets equal its automatic derivatives, and worker threads give the
tables one process gives."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rmp.config.compose import compose
from rmp.flights.experiment import Experiment
from tests.conftest import run_rmp

SHORT = ["sim.duration=0.5"]


def _flight(cfg, gains):
    """(the Flight, its start as a tuple of arrays, its reference samples)."""
    from rmp.sim.engine import prepare

    setup = Experiment.build(cfg).setup(np.asarray(gains, dtype=float))
    flight, refs, _, _ = prepare(*setup)
    x0 = setup[4]
    return flight, tuple(np.asarray(a) for a in (x0.R, x0.p, x0.v, x0.Omega)), refs


def test_an_exported_flight_equals_the_traced_one(tmp_path, monkeypatch):
    from rmp.sim import compiled

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    cfg = compose(["controller=preconditioned", *SHORT])
    flight, x0, refs = _flight(cfg, [[5.75, 5.75, 5.05, 5.05], [3.0, 8.0, 6.0, 4.0]])
    static, arrays = compiled._split(flight, 2)
    key = compiled._Static(static)
    assert key.portable  # rmp's own field and law
    args = (arrays, x0, compiled._reference_arrays(refs), None)
    traced = compiled._compiled()(key, *args)
    monkeypatch.setattr(compiled, "_PROGRAMS", {})
    exported = compiled.program(key, args)(*args)  # traced, exported, written
    written = list((tmp_path / compiled.EXPORTED).glob("*.jax"))
    assert len(written) == 1
    monkeypatch.setattr(compiled, "_PROGRAMS", {})
    loaded = compiled.program(key, args)(*args)  # deserialised from the file
    for a, b in ((traced, exported), (traced, loaded)):
        assert np.array_equal(np.asarray(a[0]["status"]), np.asarray(b[0]["status"]))
        for name, value in a[0]["metrics"].items():
            np.testing.assert_array_equal(np.asarray(b[0]["metrics"][name]), np.asarray(value), err_msg=name)
    written[0].write_bytes(b"damaged")  # a damaged file is traced again, not trusted
    monkeypatch.setattr(compiled, "_PROGRAMS", {})
    again = compiled.program(key, args)(*args)
    np.testing.assert_array_equal(
        np.asarray(again[0]["metrics"]["u2_l2"]), np.asarray(traced[0]["metrics"]["u2_l2"])
    )


FIELD = (
    "from rmp.examples.maze_follower import corridors\n\n\n"
    "def f(x, y, z):\n    return corridors(x, y, z, speed={speed})\n"
)


def test_an_edited_user_field_is_flown_as_edited_in_a_new_process(tmp_path):
    """A flight of user code (the preconditioned law flies X) is never exported: its key names
    the function, not its text; each process traces the module as it is on disk."""
    (tmp_path / "cache").mkdir()
    script = (
        "import sys, numpy as np\n"
        "from rmp.config.compose import compose\n"
        "from rmp.flights.experiment import fly\n"
        "cfg = compose(['field=python', 'field._target_=userfield.f', 'controller=preconditioned',"
        " 'sim.duration=0.5'])\n"
        "print(float(fly(cfg, np.array([[5.75, 5.75, 5.05, 5.05]])).metrics['pos_rms'][0]))\n"
    )
    env = {"RMP_JAX_CACHE": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    results = []
    for speed in (0.5, 0.6, 0.5):
        (tmp_path / "userfield.py").write_text(FIELD.format(speed=speed))
        done = subprocess.run(
            [sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr[-2000:]
        results.append(float(done.stdout.split()[-1]))
    assert results[0] != results[1] and results[0] == results[2]
    assert not list((tmp_path / "cache").glob("exported/*.jax"))


@pytest.mark.parametrize("controller", ["euclidean", "preconditioned"])
def test_the_references_jets_equal_its_automatic_derivatives(controller):
    """The reference is differentiated by jets before a jax flight (no tracing); jax's nested
    jvp of the same field agrees to rounding."""
    from rmp.world.reference import field_derivatives, reference_autodiff

    experiment = Experiment.build(compose([f"controller={controller}"]))
    assert not reference_autodiff(experiment.field, "jax")
    p = experiment.curve.position(experiment.curve.grid(0.01))
    jets = field_derivatives(experiment.field, "flow", p, autodiff=False)
    jvps = field_derivatives(experiment.field, "flow", p, autodiff=True)
    scale = np.abs(jvps).max(axis=(1, 2), keepdims=True)
    np.testing.assert_allclose(jets, jvps, rtol=0, atol=1e-12 * scale.max())
    X, DX = field_derivatives(experiment.field, "jacobian", p, autodiff=False)
    Xa, DXa = field_derivatives(experiment.field, "jacobian", p, autodiff=True)
    np.testing.assert_allclose(DX, DXa, rtol=0, atol=1e-12 * np.abs(DXa).max())


def test_a_field_only_jax_can_differentiate_is_differentiated_by_jax():
    from rmp.world.fields import CoordinateField
    from rmp.world.reference import reference_autodiff

    def arctan_field(x, y, z):
        import jax.numpy as jnp

        return (0.5 + 0 * x, jnp.arctan(1.5 - y), -z)

    assert reference_autodiff(CoordinateField(arctan_field), "jax")
    assert not reference_autodiff(CoordinateField(arctan_field), "numpy")


def test_worker_threads_write_the_tables_one_process_writes(tmp_path):
    grid = ["sweep.grid.kR=5.75", "sweep.grid.kOmega=2.575", "sweep.grid.kq=3,6", "sweep.grid.kv=2,4,6"]
    grid += ["sweep.chunk_size=2", *SHORT]
    tables = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        run_rmp(["sweep", "--quiet", "--workers", str(workers), "--out", str(out), *grid])
        tables.append(next(out.glob("sweep_*.csv")).read_bytes())
    assert tables[0] == tables[1]


def test_worker_threads_start_with_jax_imported():
    """Two worker threads importing jax at once can see it half-initialised: the pool's own
    thread imports jax and the compiled engine before any worker thread starts."""
    probe = (
        "import sys\n"
        "from rmp.studies.executors import process_pool\n"
        "assert 'jax' not in sys.modules\n"
        "with process_pool(2, threads=True):\n"
        "    print(all(m in sys.modules for m in ('jax', 'jax.export', 'rmp.sim.compiled')))\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "True"
