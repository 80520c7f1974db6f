"""Bad input: every category is refused with its own exception, whose report (code, field,
index, column, value, bound) and message name the entry and the bound it broke; and a fuzz
test: whatever is sprinkled into the inputs, a call raises a ModalbrakeError or returns
finite, positive boxes that hold every joint row (no NaN ever leaves the core)."""

import math

import numpy as np
import pytest

import modalbrake as mb
from modalbrake import (InfeasibleLimitsError, InvalidInputError, Limits, ModalbrakeError, NotPositiveDefiniteError,
                        NotSymmetricError, Result, TorqueBoundsError)
from test_modal_limits import Case, assert_feasible, random_limits, random_spd

FIELDS = ("q_min", "q_max", "dq_max", "ddq_max", "dddq_max", "tau_min", "tau_max", "dtau_max")
UNITS = dict(q_min="rad", q_max="rad", dq_max="rad/s", ddq_max="rad/s^2", dddq_max="rad/s^3", tau_min="Nm",
             tau_max="Nm", dtau_max="Nm/s", M="kg m^2", Mdot="kg m^2/s", dq="rad/s", ddq="rad/s^2", n="Nm")
SYMMETRIC = ("dq_max", "ddq_max", "dddq_max", "tau_max", "dtau_max")  # half-widths, must be > 0

#: A valid 3-DoF case: an SPD mass matrix (eigenvalues 0.43, 0.85, 2.22 kg m^2) and the
#: limits of Panda joints 1, 2, 4.
M3 = np.array([[2.0, 0.5, 0.1], [0.5, 1.0, 0.2], [0.1, 0.2, 0.5]])
PANDA3 = {name: getattr(Limits.panda().subset([0, 1, 3]), name) for name in FIELDS}


def limits(**changes) -> Limits:
    """The Panda 3-DoF limits (tau_min given explicitly) with entries changed: name=(index, value)."""
    values = {name: np.array(PANDA3[name], dtype=float) for name in FIELDS}
    for name, (index, value) in changes.items():
        values[name][index] = value
    return Limits(**values)


def raises(call, cls, code, field, index=-1, column=-1, value=None, bound=None, message=None):
    """Calls `call`; checks the exception is exactly `cls` with this report (``code`` an
    mb.Result) and message (index, value, bound or message None: not checked)."""
    with pytest.raises(ModalbrakeError) as info:
        call()
    e = info.value
    assert type(e) is cls, f"{type(e).__name__}: {e}"
    assert isinstance(e, ValueError) == issubclass(cls, InvalidInputError)
    assert (e.code, e.field, e.column) == (code.value, field, column), str(e)
    assert index is None or e.index == index, str(e)
    for name, expected in (("value", value), ("bound", bound)):
        if expected is not None:
            actual = getattr(e, name)
            assert (math.isnan(actual) and math.isnan(expected)) or actual == expected, f"{name} = {actual}: {e}"
    if message is not None:
        assert str(e) == message
    return e


# --- NaN and inf ---------------------------------------------------------------------------------

@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("entry", [(0, 0), (1, 2), (2, 1)])
def test_not_finite_mass_matrix(value, entry):
    M = M3.copy()
    M[entry] = value
    text = f"M[{entry[0]},{entry[1]}] = {value:g} must be finite [kg m^2]"
    for call in (lambda: mb.modal_decomposition(M), lambda: mb.modal_limits(M, limits())):
        raises(call, InvalidInputError, Result.ErrorNotFinite, "M", *entry, value=value, bound=0.0, message=text)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("method", mb.MODAL_METHODS)
def test_not_finite_state(value, method):
    Mdot = np.zeros((3, 3))
    Mdot[0, 2] = value
    raises(lambda: mb.modal_limits(M3, limits(), method, Mdot=Mdot),
           InvalidInputError, Result.ErrorNotFinite, "Mdot", 0, 2,
           value=value, message=f"Mdot[0,2] = {value:g} must be finite [kg m^2/s]")
    for name in ("dq", "ddq", "n"):
        x = np.zeros(3)
        x[1] = value
        raises(lambda: mb.modal_limits(M3, limits(), method, **{name: x}),
               InvalidInputError, Result.ErrorNotFinite, name, 1,
               value=value, bound=0.0, message=f"{name}[1] = {value:g} must be finite [{UNITS[name]}]")


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("field", FIELDS)
def test_not_finite_limits(field, value):
    raises(lambda: limits(**{field: (2, value)}),
           InvalidInputError, Result.ErrorNotFinite, field, 2, value=value, bound=0.0,
           message=f"{field}[2] = {value:g} must be finite [{UNITS[field]}]")


# --- sizes ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("call, field, value, bound, message", [
    (lambda: mb.modal_limits(np.eye(7), limits()), "dq_max", 3, 7, "dq_max has size 3, expected 7"),
    (lambda: mb.modal_limits(M3[:2, :2], limits()), "dq_max", 3, 2, "dq_max has size 3, expected 2"),
    (lambda: mb.modal_limits(M3, limits(), dq=np.zeros(2)), "dq", 2, 3, "dq has size 2, expected 3"),
    (lambda: mb.modal_limits(M3, limits(), ddq=np.zeros(4)), "ddq", 4, 3, "ddq has size 4, expected 3"),
    (lambda: mb.modal_limits(M3, limits(), n=np.zeros(7)), "n", 7, 3, "n has size 7, expected 3"),
    (lambda: mb.modal_limits(M3, limits(), Mdot=np.eye(2)), "Mdot", 4, 9, "Mdot has size 4, expected 9"),
    (lambda: mb.modal_limits(M3[:, :2], limits()), "M", 6, 9, "M has size 6, expected 9"),
    (lambda: mb.modal_decomposition(M3[:2, :]), "M", 6, 4, "M has size 6, expected 4"),
    (lambda: mb.modal_decomposition(np.zeros((0, 0))), "M", 0, 1, "M has size 0, expected 1"),
    (lambda: Limits(**dict(PANDA3, ddq_max=[1.0, 2.0])), "ddq_max", 2, 3, "ddq_max has size 2, expected 3"),
    (lambda: Limits(**dict(PANDA3, q_min=np.zeros(4))), "q_min", 4, 3, "q_min has size 4, expected 3"),
], ids=["M-vs-limits", "M-smaller-than-limits", "dq", "ddq", "n", "Mdot", "M-not-square", "decomposition-not-square",
        "M-empty", "limits-field", "limits-q_min"])
def test_wrong_size(call, field, value, bound, message):
    raises(call,
           InvalidInputError, Result.ErrorWrongSize, field, value=float(value), bound=float(bound), message=message)


@pytest.mark.parametrize("name, M", [("M", np.ones(3)), ("M", np.ones((3, 3, 1))), ("Mdot", np.ones(3))])
def test_not_a_matrix(name, M):
    args = (M, limits()) if name == "M" else (M3, limits(), "conservative", M)
    raises(lambda: mb.modal_limits(*args), InvalidInputError, Result.ErrorWrongSize, name,
           message=f"{name} must be a square matrix, got shape {np.shape(M)}")


# --- symmetric positive definite -----------------------------------------------------------------

def test_not_symmetric():
    """|M_ij - M_ji| <= 1e-9 max(1, max |M|) passes (here 2e-9 kg m^2); more is refused."""
    M = M3.copy()
    M[0, 2] += 1e-12
    assert np.all(mb.modal_limits(M, limits()).dq_max > 0)
    M = M3.copy()
    M[2, 0] -= 0.25
    for call in (lambda: mb.modal_decomposition(M), lambda: mb.modal_limits(M, limits())):
        e = raises(call, NotSymmetricError, Result.ErrorNotSymmetric, "M", 0, 2, value=0.25, bound=2e-9,
                   message="M is not symmetric: M[0,2] - M[2,0] = 0.25 exceeds the tolerance 2e-09 [kg m^2]")
        assert isinstance(e, InvalidInputError)


@pytest.mark.parametrize("eigenvalue, shown", [(-0.5, "-0.5"), (0.0, "0"), (1e-9, "1e-09")],
                         ids=["negative", "zero", "below-1e-12-relative"])
def test_not_positive_definite(eigenvalue, shown):
    """The smallest eigenvalue must exceed 1e-12 times the largest (here 3000 kg m^2): refused
    for a diagonal M (exact eigenvalues, exact message) and the same M rotated (eigenvalues to
    1e-12 of the largest)."""
    message = f"M is not positive definite: eigenvalue m[0] = {shown} must be > 3e-09 [kg m^2]"
    eigenvalues = np.array([1000.0, eigenvalue, 3000.0])
    for method in mb.MODAL_METHODS:
        raises(lambda: mb.modal_limits(np.diag(eigenvalues), limits(), method),
               NotPositiveDefiniteError, Result.ErrorNotPositiveDefinite, "M",
               0, value=eigenvalue, bound=3e-9, message=message)
    R = np.linalg.qr(np.arange(9.0).reshape(3, 3) + np.eye(3))[0]
    M = (R * eigenvalues) @ R.T
    M = 0.5 * (M + M.T)
    e = raises(lambda: mb.modal_decomposition(M), NotPositiveDefiniteError, Result.ErrorNotPositiveDefinite, "M", 0)
    assert e.value == pytest.approx(eigenvalue, abs=1e-12) and e.bound == pytest.approx(3e-9, rel=1e-12)
    eigenvalues[1] = 1e-8  # > 3e-9: accepted
    assert np.all(mb.modal_limits((R * eigenvalues) @ R.T, limits()).dq_max > 0)


def test_a_mass_matrix_with_less_inertia_than_any_joint_is_refused():
    """Well conditioned but below 1e-9 kg m^2 (kMinInertia): refused with that bound, however
    small its largest eigenvalue (a 1 x 1 matrix too)."""
    for M in (np.diag([4e-10, 5e-10, 6e-10]), np.array([[1e-38]])):
        e = raises(lambda: mb.modal_decomposition(M), NotPositiveDefiniteError, Result.ErrorNotPositiveDefinite, "M", 0)
        assert e.value == pytest.approx(M.min() if M.size == 1 else 4e-10) and e.bound == 1e-9


# --- limits --------------------------------------------------------------------------------------

@pytest.mark.parametrize("value", [0.0, -1.5], ids=["zero", "negative"])
@pytest.mark.parametrize("field", SYMMETRIC)
def test_non_positive_limit(field, value):
    raises(lambda: limits(**{field: (1, value)}),
           InvalidInputError, Result.ErrorNonPositiveLimit, field, 1, value=value, bound=0.0,
           message=f"{field}[1] = {value:g} must be > 0 [{UNITS[field]}]")


@pytest.mark.parametrize("excess", [0.0, 0.5], ids=["equal", "above"])
def test_position_bounds_inverted(excess):
    q_max = PANDA3["q_max"][1]  # 1.7628 rad
    raises(lambda: limits(q_min=(1, q_max + excess)),
           InvalidInputError, Result.ErrorInvertedBounds, "q_min", 1, value=q_max + excess,
           bound=q_max, message=f"q_min[1] = {q_max + excess:g} must be below its upper bound 1.7628 [rad]")


@pytest.mark.parametrize("tau_min", [0.0, 5.0], ids=["zero", "positive"])
def test_tau_min_not_negative(tau_min):
    e = raises(lambda: limits(tau_min=(2, tau_min)),
               TorqueBoundsError, Result.ErrorTorqueBoundsExcludeZero, "tau_min", 2, value=tau_min,
               bound=0.0)
    assert "tau_min[2]" in str(e) and f"= {tau_min:g} must be < 0" in str(e) and "[Nm]" in str(e)


def test_tau_min_not_negative_message_does_not_blame_n():
    with pytest.raises(TorqueBoundsError) as info:
        limits(tau_min=(2, 0.0))
    assert " - n[" not in str(info.value)  # no n was given: the message must not subtract one


@pytest.mark.parametrize("method", mb.MODAL_METHODS)
def test_compensated_torque_bounds_exclude_zero(method):
    """n uses up a torque bound: tau_max - n <= 0 or tau_min - n >= 0 (even exactly 0) is refused."""
    n = np.array([0.0, 87.0, 0.0])  # tau_max[1] = 87 Nm
    raises(lambda: mb.modal_limits(M3, limits(), method, n=n),
           TorqueBoundsError, Result.ErrorTorqueBoundsExcludeZero, "tau_max", 1, value=0.0,
           bound=0.0, message="torque bound tau_max[1] (less the nonlinear torque n, where given) = 0 must "
                              "be > 0, else no braking torque is left [Nm]")
    n = np.array([0.0, 0.0, -88.5])  # tau_min[2] = -87 Nm
    raises(lambda: mb.modal_limits(M3, limits(), method, n=n),
           TorqueBoundsError, Result.ErrorTorqueBoundsExcludeZero, "tau_min", 2, value=1.5,
           bound=0.0, message="torque bound tau_min[2] (less the nonlinear torque n, where given) = 1.5 must "
                              "be < 0, else no braking torque is left [Nm]")
    assert np.all(mb.modal_limits(M3, limits(), method, n=[0.0, 86.9, -86.9]).dq_max > 0)


# --- infeasible states ---------------------------------------------------------------------------

@pytest.mark.parametrize("method", mb.MODAL_METHODS)
def test_torque_rate_used_up_by_mdot(method):
    """|Mdot Q| b_a >= dtau_max: no torque rate is left for jerk."""
    e = raises(lambda: mb.modal_limits(M3, limits(), method, Mdot=200.0 * np.eye(3)),
               InfeasibleLimitsError, Result.ErrorInfeasibleLimits,
               "dtau_max", index=None, bound=0.0)
    assert e.index in (0, 1, 2) and e.value <= 0.0
    assert str(e) == (f"no admissible modal box: dtau_max[{e.index}] has {e.value:g} left after the current "
                      "motion (Mdot ddq, or the current acceleration), must be > 0 [Nm/s]")


def test_orthant_current_acceleration_beyond_limits():
    """A current modal acceleration away from braking larger than the joint limits leave room for."""
    Q, _ = mb.modal_decomposition(M3)
    e = raises(lambda: mb.modal_limits(M3, limits(), "orthant", dq=Q[:, 0], ddq=20.0 * Q[:, 0]),
               InfeasibleLimitsError, Result.ErrorInfeasibleLimits, "ddq_max", 2)
    assert e.value < 0 and e.bound == 0.0 and str(e).startswith("no admissible modal box: ddq_max[2] has -")
    assert np.all(mb.modal_limits(M3, limits(), "orthant", dq=Q[:, 0], ddq=2.0 * Q[:, 0]).dq_max > 0)


# --- method --------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["Optimized", "fastest", "", None])
def test_unknown_method(method):
    with pytest.raises(ValueError) as info:
        mb.modal_limits(M3, limits(), method)
    assert not isinstance(info.value, ModalbrakeError)
    assert str(info.value) == f"method must be one of ('conservative', 'optimized', 'orthant'), not {method!r}"


def test_unknown_method_is_checked_first():
    with pytest.raises(ValueError, match="method must be one of"):
        mb.modal_limits(np.full((3, 3), np.nan), limits(), "opt")


# --- known bugs: valid but extreme limits --------------------------------------------------------

def assert_raises_or_positive(call):
    """The contract: a ModalbrakeError with a NaN-free report, or finite positive boxes."""
    try:
        ml = call()
    except ModalbrakeError as e:
        assert math.isfinite(e.value) and math.isfinite(e.bound), f"NaN in the report: {e}"
        return
    for name in ("dq_max", "dddq_max"):
        box = getattr(ml, name)
        assert np.all(np.isfinite(box)) and np.all(box > 0), f"{name} = {box}"
    width = ml.ddq_max - ml.ddq_min
    assert np.all(np.isfinite(width)) and np.all(width > 0), f"ddq box [{ml.ddq_min}, {ml.ddq_max}]"


M2 = np.array([[2.0, 0.5], [0.5, 1.0]])
LIMITS2 = dict(q_min=[-1.0, -1.0], q_max=[1.0, 1.0], dq_max=[1.0, 1.0], ddq_max=[10.0, 10.0],
               dddq_max=[1000.0, 1000.0], tau_max=[10.0, 10.0], dtau_max=[1000.0, 1000.0])


def limits2(field, value) -> Limits:
    values = {name: list(v) for name, v in LIMITS2.items()}
    values[field][1] = value
    return Limits(**values)


@pytest.mark.parametrize("method", ["optimized", "orthant"])
@pytest.mark.parametrize("field", ["dq_max", "ddq_max", "dddq_max", "dtau_max"])
def test_subnormal_limit_gives_no_nan(field, method):
    assert_raises_or_positive(lambda: mb.modal_limits(M2, limits2(field, 1e-310), method))


@pytest.mark.parametrize("field", ["ddq_max", "dddq_max"])
def test_huge_limit_gives_positive_conservative_box(field):
    assert_raises_or_positive(lambda: mb.modal_limits(M2, limits2(field, 1e308), "conservative"))


def test_tiny_limit_gives_positive_conservative_box():
    assert_raises_or_positive(lambda: mb.modal_limits(M2, limits2("dq_max", 1e-300), "conservative"))


# --- fuzz ----------------------------------------------------------------------------------------

#: Sprinkled into the inputs, replacing an entry or multiplying it.
SPRINKLE = (np.nan, np.inf, -np.inf, 1e308, 1e300, -1e300, 1e150, 1e-150, 1e-310, 0.0, -0.0, -1.0)


def test_fuzz_never_returns_nan(rng, count):
    """`count` random cases (n = 1..8, random method, optional inputs sometimes omitted) with
    1-3 entries of M, Mdot, dq, ddq, n or the limits replaced or multiplied by a SPRINKLE
    value (M and Mdot kept symmetric in 70 % of cases). Every call raises a ModalbrakeError
    whose message names its field, or returns finite, positive boxes; when every input is
    finite and below 1e100 in magnitude, the boxes also hold every row (1e-12 relative)."""
    returned = 0
    for _ in range(count):
        dofs = int(rng.integers(1, 9))
        L = random_limits(rng, dofs)
        Mdot = rng.normal(0.0, 0.3, (dofs, dofs))
        arrays = dict(M=random_spd(rng, dofs), Mdot=Mdot + Mdot.T, dq=rng.uniform(-1.0, 1.0, dofs) * L.dq_max,
                      ddq=0.01 * rng.uniform(-1.0, 1.0, dofs) * L.ddq_max,
                      n=rng.uniform(-0.3, 0.3, dofs) * L.tau_max, **{f: getattr(L, f).copy() for f in FIELDS})
        for _ in range(int(rng.integers(1, 4))):
            name = str(rng.choice(list(arrays)))
            a = arrays[name]
            index = tuple(int(rng.integers(0, s)) for s in a.shape)
            v = SPRINKLE[int(rng.integers(len(SPRINKLE)))]
            with np.errstate(all="ignore"):
                a[index] = v if rng.uniform() < 0.5 else a[index] * v
            if a.ndim == 2 and rng.uniform() < 0.7:
                a[index[::-1]] = a[index]
        state = {name: None if rng.uniform() < 0.2 else arrays[name] for name in ("Mdot", "dq", "ddq", "n")}
        method = mb.MODAL_METHODS[int(rng.integers(len(mb.MODAL_METHODS)))]
        try:
            limits = Limits(**{f: arrays[f] for f in FIELDS})
            ml = mb.modal_limits(arrays["M"], limits, method, **state)
        except ModalbrakeError as e:
            assert e.field and e.field in str(e), f"{type(e).__name__} does not name its field: {e}"
            continue
        returned += 1
        for name in ("dq_max", "ddq_min", "ddq_max", "dddq_max", "tau_min", "tau_max"):
            assert np.all(np.isfinite(getattr(ml, name))), f"{name} = {getattr(ml, name)}"
        assert_raises_or_positive(lambda: ml)
        if all(np.all(np.isfinite(a)) and np.abs(a).max() < 1e100 for a in arrays.values()):
            assert_feasible(ml, Case(M=arrays["M"], limits=limits, **state))
    assert returned >= count // 20, f"only {returned} of {count} calls returned boxes"
