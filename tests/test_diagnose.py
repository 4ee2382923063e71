"""The frozen-time diagnostic: the Remark's 1-D formulas, 3-D derivatives, the command."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.geometry.linearisation import added_stiffness_damping, eigenvalues, error_matrix
from rmp.geometry.metric import F_lambda, F_lambda_prime, difference_tensor
from tests.conftest import assert_provenance, assert_refused, central_difference, run_rmp


# A 1-D field with its derivatives by hand: X = 0.5 + 0.3 sin(2x) + 0.1 x
def X(x):
    return 0.5 + 0.3 * np.sin(2 * x) + 0.1 * x


def dX(x):
    return 0.6 * np.cos(2 * x) + 0.1


def ddX(x):
    return -1.2 * np.sin(2 * x)


def test_F_lambda_prime_is_the_derivative_of_F_lambda():
    x = np.linspace(-2, 2, 41)
    for lam in (0.5, 1.0, 3.0):
        numeric = central_difference(lambda s: F_lambda(X(s), dX(s), lam), x, 1e-3)
        np.testing.assert_allclose(F_lambda_prime(X(x), dX(x), ddX(x), lam), numeric, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("lam", [0.7, 1.0, 2.5])
def test_one_dimensional_diagnostic_is_the_remarks_linearisation(lam):
    """Remark rm:preconditioner-gains-linearization: k_v -> k_v - 2 F v_d, k_x -> k_x - F' v_d^2
    (the full law); Section V's law changes the damping only, k_v -> k_v - F v_d."""
    x = np.linspace(-2, 2, 41)
    v = 0.4 + 0.5 * np.cos(x)  # v_d, not the field's value: any nominal motion
    kx, kv = 5.75, 5.05
    mu, dmu, ddmu = lam * X(x)[:, None], lam * dX(x)[:, None, None], lam * ddX(x)[:, None, None, None]
    F, Fp = F_lambda(X(x), dX(x), lam), F_lambda_prime(X(x), dX(x), ddX(x), lam)
    dK, dD = added_stiffness_damping("full", mu, dmu, ddmu, v[:, None])
    np.testing.assert_allclose(kx + dK[:, 0, 0], kx - Fp * v**2, rtol=1e-12)
    np.testing.assert_allclose(kv + dD[:, 0, 0], kv - 2 * F * v, rtol=1e-12)
    dK5, dD5 = added_stiffness_damping("section5", mu, dmu, ddmu, v[:, None])
    np.testing.assert_array_equal(dK5, 0.0)
    np.testing.assert_allclose(kv + dD5[:, 0, 0], kv - F * v, rtol=1e-12)
    # the eigenvalues of the Remark's 2x2 matrix: the roots of s^2 + (k_v - 2 F v) s + (k_x - F' v^2)
    w = eigenvalues(error_matrix(kx + dK, kv + dD))
    for k in range(len(x)):
        roots = np.roots([1.0, kv - 2 * F[k] * v[k], kx - Fp[k] * v[k] ** 2])
        np.testing.assert_allclose(np.sort_complex(w[k]), np.sort_complex(roots), rtol=1e-10, atol=1e-12)


def test_three_dimensional_stiffness_is_the_derivative_of_T_along_the_field(X, rng):
    """dK[:, k] = d/dp_k T(v, v) with mu = lam X(p): against central differences of the whole map."""
    lam = 1.3
    p = np.column_stack([rng.uniform(0.1, 0.9, 6), rng.uniform(-1.8, 0.2, 6), np.ones(6)])
    v = rng.normal(size=(6, 3))
    F, J, H = X.with_hessian(p)
    dK, dD = added_stiffness_damping("full", lam * F, lam * J, lam * H, v)

    def T_at(q):
        Fq, Jq = X.with_jacobian(q)
        return difference_tensor(lam * Fq, lam * Jq, v, v)

    for k in range(3):
        step = np.eye(3)[k]
        numeric = central_difference(lambda h: T_at(p + h[..., None] * step), np.zeros((6, 1))[:, 0], 1e-4)
        np.testing.assert_allclose(dK[:, :, k], numeric, rtol=1e-7, atol=1e-9)
    # the damping is T(v, .) + T(., v), a linear map: compare with T applied to a vector
    w = rng.normal(size=(6, 3))
    np.testing.assert_allclose(
        np.einsum("bij,bj->bi", dD, w),
        difference_tensor(lam * F, lam * J, v, w) + difference_tensor(lam * F, lam * J, w, v),
        rtol=1e-12,
        atol=1e-14,
    )


def test_euclidean_error_matrix_has_the_pd_roots():
    w = eigenvalues(error_matrix(5.75 * np.eye(3)[None], 5.05 * np.eye(3)[None]))[0]
    roots = np.roots([1.0, 5.05, 5.75])
    np.testing.assert_allclose(np.sort(w.real), np.sort(np.repeat(roots, 3)), rtol=1e-12)


def test_diagnose_writes_tables_and_figures(tmp_path):
    out = tmp_path / "dg"
    run_rmp(
        ["diagnose", "--quiet", "--out", str(out), "experiment=exact", "diagnose.dt=0.05", "sim.duration=2"]
    )
    assert_provenance(out, "diagnose")
    table = pd.read_csv(out / "data" / "diagnose_exact.csv")
    assert {
        "euclidean_abscissa",
        "section5_damping_t",
        "full_stiffness_t",
        "helps",
        "pos_err_euclidean",
    } <= set(table.columns)
    assert np.isfinite(table.drop(columns=["corridor"]).to_numpy(float)).all()
    np.testing.assert_allclose(
        table["euclidean_abscissa"], np.roots([1.0, 5.05, 5.75]).real.max(), rtol=1e-12
    )
    summary = pd.read_csv(out / "diagnose_summary.csv")
    assert summary.loc[0, "corridor"] == "all" and summary.loc[0, "helps"] == pytest.approx(
        table["helps"].mean()
    )
    corridor_2 = summary.set_index("corridor").loc["2"]
    assert corridor_2["helps"] == pytest.approx(table.loc[table["corridor"] == 2, "helps"].mean())
    assert (out / "figures" / "diagnose_exact.png").stat().st_size > 0


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["diagnose.gains=mine"], "diagnose.gains must be one of same, own; got 'mine'"),
        (["controller=euclidean"], "rmp diagnose needs controller=preconditioned"),
        (["diagnose.simulate=maybe"], "diagnose.simulate: Value 'maybe' is not a valid bool"),
    ],
)
def test_bad_diagnose_input_is_refused(tmp_path, args, fragment):
    out = tmp_path / "out"
    assert_refused(["diagnose", "--out", str(out)] + args, fragment, out)
