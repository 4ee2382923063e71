"""Trust, round 3 (issues 42 and 43): executors, signals, caches, locks. Each test failed on the
behaviour before it."""

from __future__ import annotations

import shutil

import numpy as np

from rmp.config.compose import compose_node

# -- 3. a cache entry carries its key and its content's hash ---------------------------------


def test_a_composition_copied_over_another_key_is_ignored(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    compose_node(["controller=euclidean", "gains.kq=9"])
    (nine,) = (tmp_path / "configs").glob("*")
    plain_kq = compose_node(["controller=euclidean"]).gains.kq
    (plain,) = set((tmp_path / "configs").glob("*")) - {nine}
    shutil.copyfile(nine, plain)
    capsys.readouterr()
    assert compose_node(["controller=euclidean"]).gains.kq == plain_kq != 9
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not match its key" in err[0] and plain.name in err[0]


def test_a_curve_copied_over_another_key_or_edited_is_integrated_again(tmp_path, monkeypatch, capsys):
    from rmp.world import reference
    from tests.test_programs import _maze_curve_inputs

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    field, inputs = _maze_curve_inputs()
    made = reference.integral_curve(field, *inputs)
    (kept,) = (tmp_path / "curves").glob("*.npz")
    moved = (np.add(inputs[0], [0.0, 0.01, 0.0]), *inputs[1:])
    reference.integral_curve(field, *moved)
    (other,) = set((tmp_path / "curves").glob("*.npz")) - {kept}
    original = kept.read_bytes()
    shutil.copyfile(other, kept)
    capsys.readouterr()
    t = made.grid(0.01)
    assert np.array_equal(reference.integral_curve(field, *inputs).position(t), made.position(t))
    assert "does not match its key" in capsys.readouterr().err
    kept.write_bytes(original[:-1] + bytes([original[-1] ^ 1]))  # same key, edited content
    assert np.array_equal(reference.integral_curve(field, *inputs).position(t), made.position(t))
    assert "does not match its key" in capsys.readouterr().err


def test_a_kept_file_reads_back_only_under_its_own_name(tmp_path, capsys):
    from rmp.runtime import keep, read_kept

    keep(tmp_path / "a.jax", b"program a")
    assert read_kept(tmp_path / "a.jax") == b"program a" and read_kept(tmp_path / "b.jax") is None
    shutil.copyfile(tmp_path / "a.jax", tmp_path / "b.jax")
    assert read_kept(tmp_path / "b.jax") is None
    assert capsys.readouterr().err.count("\n") == 1
