"""Start-up paid once: an exported flight equals a traced one, user code is never kept across
processes, the reference's jets equal its automatic derivatives, and worker threads give the
tables one process gives."""

from __future__ import annotations

import numpy as np
import pytest

from rmp.config.compose import compose
from rmp.flights.experiment import Experiment
from tests.conftest import run_python, run_rmp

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
    args = (arrays, x0, compiled._reference_arrays(refs, flight), None)
    traced = compiled._compiled()(key, *args)
    monkeypatch.setattr(compiled, "_PROGRAMS", {})
    exported = compiled.program(key, args)(*args)  # traced, exported, written
    written = list((tmp_path / compiled.EXPORTED).glob("*.jax"))
    assert len(written) == 1
    monkeypatch.setattr(compiled, "_PROGRAMS", {})
    loaded = compiled.program(key, args)(*args)  # deserialised from the file
    for a, b in ((traced, exported), (traced, loaded)):
        assert np.array_equal(np.asarray(a[0].status), np.asarray(b[0].status))
        for name, value in a[0].metrics.items():
            np.testing.assert_array_equal(np.asarray(b[0].metrics[name]), np.asarray(value), err_msg=name)
    written[0].write_bytes(b"damaged")  # a damaged file is traced again, not trusted
    monkeypatch.setattr(compiled, "_PROGRAMS", {})
    again = compiled.program(key, args)(*args)
    np.testing.assert_array_equal(
        np.asarray(again[0].metrics["u2_l2"]), np.asarray(traced[0].metrics["u2_l2"])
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
        results.append(float(run_python(script, cwd=tmp_path, env=env).split()[-1]))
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
        "from rmp.infra.executors import process_pool\n"
        "assert 'jax' not in sys.modules\n"
        "with process_pool(2, threads=True):\n"
        "    print(all(m in sys.modules for m in ('jax', 'jax.export', 'rmp.sim.compiled')))\n"
    )
    assert run_python(probe, timeout=120) == "True"


def _maze_curve_inputs():
    from rmp.flights.experiment import build_field, build_maze

    cfg = compose([])
    maze = build_maze(cfg)
    r = cfg.reference
    end = maze.corridors[-1].tangent.tolist() + [0.0]
    return build_field(cfg, "field", maze), (r.p0, r.p_end, end, r.end_radius, r.t_max, r.rtol, r.atol)


def test_the_dense_output_is_scipys_to_the_bit():
    """The reference's DOP853 continuous extension, evaluated by rmp's own arrays, equals
    scipy's OdeSolution of the same integration at random times, at every step boundary
    (where the earlier step is scipy's choice too) and at both ends."""
    from scipy.integrate import solve_ivp

    from rmp.world.reference import DenseOutput

    field, (p0, p_end, _, _, _, rtol, atol) = _maze_curve_inputs()
    sol = solve_ivp(
        lambda _t, q: field(q[None])[0],
        (0.0, 3.0),
        np.asarray(p0, float),
        "DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=True,
    )
    dense = DenseOutput.of(sol.sol)
    t = np.concatenate([np.random.default_rng(0).uniform(0.0, 3.0, 2000), sol.sol.ts, [0.0, 3.0]])
    assert np.array_equal(dense(t), sol.sol(t))
    broken = DenseOutput(dense.ts, dense.t_old, dense.h, dense.y_old, dense.F[:, ::-1])
    assert not np.allclose(broken(t), sol.sol(t))


def test_a_kept_reference_is_read_back_whole_and_a_damaged_one_integrated_again(tmp_path, monkeypatch):
    from rmp.world import reference

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    field, inputs = _maze_curve_inputs()
    made = reference.integral_curve(field, *inputs)
    (kept,) = (tmp_path / "curves").glob("*.npz")
    integrated = reference._integrate

    def refuse(*_):
        raise AssertionError("integrated again")

    monkeypatch.setattr(reference, "_integrate", refuse)
    read = reference.integral_curve(field, *inputs)
    t = made.grid(0.01)
    assert (read.t_f, read.path_length) == (made.t_f, made.path_length)
    assert np.array_equal(read.position(t), made.position(t))
    with pytest.raises(AssertionError, match="integrated again"):  # another start is another curve
        reference.integral_curve(field, np.add(inputs[0], [0.0, 0.01, 0.0]), *inputs[1:])
    kept.write_bytes(b"damaged")
    monkeypatch.setattr(reference, "_integrate", integrated)
    again = reference.integral_curve(field, *inputs)
    assert np.array_equal(again.position(t), made.position(t))


def test_a_users_field_is_never_kept(tmp_path, monkeypatch):
    """A field of a module outside rmp is named, not read, by the key: its curve is integrated
    in each process, so that an edited module flies as edited."""
    from rmp.world.reference import integral_curve

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    cfg = compose(["field=python", "field._target_=tests.fields_for_tests.corridors_atan"])
    integral_curve(Experiment.build(cfg).field, *_maze_curve_inputs()[1])
    assert not (tmp_path / "curves").exists()


def test_a_kept_composition_is_hydras_and_an_edited_tree_composes_again(tmp_path, monkeypatch):
    """The composed nodes read back equal Hydra's own composition; editing a file of the tree
    (a copy of it here) or an override makes another composition."""
    import shutil

    from omegaconf import OmegaConf

    from rmp.config import compose as composing
    from rmp.config.tree import config_dir

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path / "cache"))
    tree = tmp_path / "conf"
    shutil.copytree(config_dir(), tree)
    monkeypatch.setattr(composing, "config_dir", lambda: tree)
    overrides = ["controller=preconditioned", "controller.lam=3"]
    hydra = composing._hydra_node(overrides, "config")
    first = composing.compose_node(overrides)
    (kept,) = (tmp_path / "cache" / "configs").glob("*.json")
    second = composing.compose_node(overrides)
    assert OmegaConf.to_container(first) == OmegaConf.to_container(second) == OmegaConf.to_container(hydra)
    assert OmegaConf.is_struct(second) and composing.typed(second) == composing.typed(hydra)
    assert composing.compose_node(["controller=preconditioned", "controller.lam=4"]).controller.lam == 4
    sim = tree / "sim" / "default.yaml"
    sim.write_text(sim.read_text().replace("control_rate: 500", "control_rate: 400"))
    assert composing.compose_node(overrides).sim.control_rate == 400
    kept.write_text("{damaged")
    monkeypatch.setattr(composing, "_compose_key", lambda *_: kept.name)
    assert OmegaConf.to_container(composing.compose_node(overrides))["sim"]["control_rate"] == 400


def test_a_process_composes_the_same_overrides_once_and_returns_copies(tmp_path, monkeypatch):
    """The same overrides of the same tree are composed and checked once per process; each
    caller gets its own copy, and an edited tree composes again."""
    import shutil

    from rmp.config import compose as composing
    from rmp.config.tree import config_dir

    tree = tmp_path / "conf"
    shutil.copytree(config_dir(), tree)
    monkeypatch.setattr(composing, "config_dir", lambda: tree)
    monkeypatch.setattr(composing, "_COMPOSED", {})
    calls, typed = [], composing.typed
    monkeypatch.setattr(composing, "typed", lambda node, name: calls.append(name) or typed(node, name))
    overrides = ["controller=preconditioned", "controller.lam=3"]
    first = composing.compose(overrides)
    first.sim.control_rate = 1.0  # a caller's change stays its own
    second = composing.compose(overrides)
    assert len(calls) == 1 and second is not first and second.sim.control_rate == 500
    sim = tree / "sim" / "default.yaml"
    sim.write_text(sim.read_text().replace("control_rate: 500", "control_rate: 400"))
    assert composing.compose(overrides).sim.control_rate == 400 and len(calls) == 2


def test_an_override_with_an_interpolation_is_composed_each_time(tmp_path, monkeypatch):
    from rmp.config import compose as composing

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    monkeypatch.setenv("RMP_TEST_LAM", "2.5")
    assert (
        composing.compose(
            ["controller=preconditioned", "controller.lam=${oc.env:RMP_TEST_LAM}"]
        ).controller.lam
        == 2.5
    )
    assert not (tmp_path / "configs").exists()


def test_fields_of_one_family_and_references_of_other_lengths_share_one_program():
    """The maze field's real parameters are arguments and a padded horizon hides N: two fields
    of other v0, gamma and sigma (references of other lengths) make the same program; a
    static choice (the saturation's order) makes another."""
    from rmp.sim import compiled

    def key(*overrides):
        cfg = compose(["controller=preconditioned", "sim.horizon_block=8192", *overrides])
        flight, _, refs = _flight(cfg, [[5.75, 5.75, 5.05, 5.05]])
        static, arrays = compiled._split(flight, 1)
        return compiled._Static(static).key, flight.N, arrays["field"]

    a, b = key(), key("field.v0=0.45", "field.gamma=2.5", "field.sigma=0.3")
    assert a[1] != b[1] and a[0] == b[0]
    assert float(a[2]["v0"]) != float(b[2]["v0"]) == 0.45
    assert key("field.saturation_order=6")[0] != a[0]
    assert key("sim.horizon_block=0")[0] != key("sim.horizon_block=0", "field.v0=0.45")[0]  # N differs


def test_worker_threads_compose_at_once(monkeypatch):
    """Hydra's GlobalHydra is one per process: threads composing at once (a study's samples on
    the jax engine) take turns instead of failing with 'GlobalHydra is already initialized'."""
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setenv("RMP_JAX_CACHE", "")  # every call composes with Hydra
    overrides = [[f"controller.lam={lam}", "controller=preconditioned"] for lam in range(1, 13)]
    with ThreadPoolExecutor(4) as pool:
        lams = list(pool.map(lambda o: compose(o).controller.lam, overrides))
    assert lams == list(range(1, 13))


@pytest.mark.parametrize("overrides", [[], ["controller=hybrid", "experiment=inexact"], ["plant=multirotor"]])
def test_the_configs_yaml_is_omegaconfs(overrides):
    """rmp writes a config's YAML with OmegaConf's dumper from plain data: the text OmegaConf's
    to_yaml writes of the same nodes, whole and by section."""
    from omegaconf import OmegaConf

    from rmp.config.compose import to_yaml
    from rmp.config.values import plain, select

    cfg = compose(overrides)
    assert to_yaml(cfg) == OmegaConf.to_yaml(OmegaConf.create(plain(cfg)))
    for section in ("gains", "controller", "field", "sim"):
        assert to_yaml(cfg, section) == OmegaConf.to_yaml(OmegaConf.create(select(cfg, section))), section


def test_chunks_of_one_config_share_their_reference_samples():
    """The reference's samples on the control grid are taken once for every chunk that flies
    them (and again for another grid or field)."""
    cfg = compose(["controller=preconditioned", "controller.form=full", *SHORT])
    one = _flight(cfg, [[5.75, 5.75, 5.05, 5.05]])[2]
    two = _flight(cfg, [[3.0, 8.0, 6.0, 4.0], [1.0, 2.0, 3.0, 4.0]])[2]
    assert one is two and one.DX_d is not None
    other = _flight(compose(["controller=preconditioned", "sim.duration=0.4"]), [[5.75, 5.75, 5.05, 5.05]])[2]
    assert other.DX_d is None  # the default form needs no X, DX at p_d
    assert other is not one and len(other.t) < len(one.t)
    np.testing.assert_array_equal(other.p, one.p[: len(other.t)])


def test_reproduces_experiments_share_their_programs():
    """rmp reproduce pads both experiments' horizons to the longer one's control samples: the
    integral curve's and the other curve's flights of a law are one program."""
    from rmp import reproduce
    from rmp.control.laws import PAPER_LAWS
    from rmp.sim import compiled

    base = reproduce._configs(PAPER_LAWS, ["sim.substeps=2"])
    block = reproduce._shared_horizon(base)
    keys, lengths = [], []
    for e in ("exact", "inexact"):
        flight = _flight(reproduce._padded(base[e]["preconditioned"], block), [[5.75, 5.75, 5.05, 5.05]])[0]
        keys.append(compiled._Static(compiled._split(flight, 1)[0]).key)
        lengths.append(flight.N + 1)
    assert lengths[0] != lengths[1] and block == max(lengths) and keys[0] == keys[1]
    assert reproduce._shared_horizon(reproduce._configs(PAPER_LAWS, ["sim.engine=numpy"])) == 0


def test_a_composition_with_a_key_the_schema_lacks_is_never_kept(tmp_path, monkeypatch):
    """Read back, nodes are plain mappings that cannot be held to the schema's keys: such a
    composition is refused with the same message every time and never kept."""
    from rmp.errors import UserError

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    messages = []
    for _ in range(2):
        with pytest.raises(UserError) as refused:
            compose(["+sim.foo=1"])
        messages.append(str(refused.value))
    assert messages[0] == messages[1] and messages[0].startswith("unknown key 'sim.foo'; keys under 'sim'")
    assert not list((tmp_path / "configs").glob("*.json"))
    compose(["sim.substeps=3"])
    assert len(list((tmp_path / "configs").glob("*.json"))) == 1


@pytest.mark.parametrize(
    "given, before, expected",
    [
        (None, False, "--xla_cpu_use_fusion_emitters=false"),
        ("--xla_cpu_use_fusion_emitters=true", False, "--xla_cpu_use_fusion_emitters=true"),
        ("--xla_dump_to=/nowhere", False, "--xla_dump_to=/nowhere --xla_cpu_use_fusion_emitters=false"),
        (None, True, None),
    ],
)
def test_xla_flags_are_set_only_where_the_user_and_jax_have_not(given, before, expected):
    """rmp adds its XLA emitter flag to XLA_FLAGS, keeps the user's own setting of it, and sets
    nothing once jax has made its backends (XLA would not read it; jax's cache key would)."""
    import json
    import os

    code = (
        "import os, json, jax\n"
        + ("jax.numpy.zeros(1)\n" if before else "")
        + "from rmp.runtime import set_up_jax\nset_up_jax()\nprint(json.dumps(os.environ.get('XLA_FLAGS')))"
    )
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"} | ({"XLA_FLAGS": given} if given else {})
    assert json.loads(run_python(code, timeout=None, env=env).splitlines()[-1]) == expected
