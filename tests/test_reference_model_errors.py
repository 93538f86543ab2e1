"""Invalid physical data raises ModelError naming the body and the field."""

import numpy as np
import pytest

from kanechain.components import Wheel
from kanechain.derivation.model import Body, Chain, Hinge, Hub, Model, ModelError
from kanechain.derivation.samples import random_inertia, random_rotation


def _body(**over):
    rng = np.random.default_rng(3)
    kw = dict(mass=2.0, I_Sc_S=random_inertia(rng, 2.0), r_ScS_S=[0.1, 0.5, -0.2],
              r_SP_P=[0.3, 0.0, 1.0], s_hat_S=[0.0, 0.6, 0.8], dcm_S0P=random_rotation(rng),
              where="arm.body[2]")
    kw.update(over)
    return Body(**kw)


def _raises(fn, where, words):
    with pytest.raises(ModelError) as e:
        fn()
    text = str(e.value)
    assert e.value.where == where
    assert text.startswith(f"{where}: ")
    for w in words:
        assert w in text, text
    return e.value


@pytest.mark.parametrize("field, value, words", [
    ("mass", -1.0, ["must be >= 0", "-1.0"]),
    ("s_hat_S", [0.0, 0.0, 0.0], ["axis has zero length"]),
    ("s_hat_S", [0.0, 0.6, 0.9], ["not a unit vector"]),
    ("dcm_S0P", [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], ["not orthonormal"]),
    ("dcm_S0P", [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]], ["left-handed"]),
    ("I_Sc_S", [[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], ["not symmetric"]),
    ("I_Sc_S", [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -0.5]], ["not positive semidefinite"]),
    ("I_Sc_S", [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]], ["triangle inequality"]),
    ("r_ScS_S", [1.0, float("nan"), 0.0], ["non-finite"]),
    ("r_SP_P", [1.0, 2.0], ["expected 3 numbers"]),
])
def test_body_field_errors(field, value, words):
    _raises(lambda: _body(**{field: value}), f"arm.body[2].{field}", words)


@pytest.mark.parametrize("hinge, field, words", [
    (Hinge(k=-1.0), "k", ["must be >= 0", "-1.0"]),
    (Hinge(c=-0.5), "c", ["must be >= 0"]),
    (Hinge(theta="a lot"), "theta", ["expected a number"]),
    (Hinge(u_motor=float("inf")), "u_motor", ["not finite"]),
    (Hinge(locked=1), "locked", ["true or false"]),
])
def test_hinge_errors_name_the_body(hinge, field, words):
    """The body's hinge is checked with the body's name, field by field."""
    _raises(lambda: _body(hinge=hinge), f"arm.body[2].{field}", words)


def test_body_holds_a_plain_hinge_of_floats():
    wheel = Wheel(mass=1.0, J_s=0.1, J_t=0.05, theta=1, theta_dot=2, k=3, locked=False)
    b = _body(hinge=wheel)
    assert type(b.hinge) is Hinge
    assert b.hinge == Hinge(theta=1.0, theta_dot=2.0, k=3.0)
    assert all(type(getattr(b.hinge, f)) is float for f in ("theta", "theta_dot", "k", "c"))
    assert b.with_hinge(k=4.0).hinge.k == 4.0 and b.hinge.k == 3.0


def test_hub_errors():
    _raises(lambda: Hub(-5.0, np.eye(3)), "hub.mass", ["must be > 0"])
    _raises(lambda: Hub(5.0, np.diag([1.0, 1.0, 0.0])), "hub.I_Bc_B", ["not positive definite"])


def test_singular_effector_mass_matrix_names_the_body():
    """A chain whose last body is massless and inertialess: its hinge moves
    nothing, M_theta (Eq. 48) is singular."""
    b1 = _body(where="arm.body[1]")
    b2 = _body(mass=0.0, I_Sc_S=np.zeros((3, 3)), where="arm.body[2]")
    hub = Hub(10.0, np.diag([3.0, 4.0, 5.0]))
    err = _raises(lambda: Model(hub, [Chain("arm", [b1, b2])]), "arm.body[2]", ["M_theta", "singular"])
    assert "effector mass matrix" in err.message


def test_axis_through_point_mass_is_singular():
    """A point mass on its own spin axis: mass but no inertia about the axis."""
    b = _body(mass=1.0, I_Sc_S=np.zeros((3, 3)), r_ScS_S=[0.0, 0.6, 0.8], s_hat_S=[0.0, 0.6, 0.8],
              where="arm.body[1]")
    hub = Hub(10.0, np.diag([3.0, 4.0, 5.0]))
    _raises(lambda: Model(hub, [Chain("arm", [b])]), "arm.body[1]", ["singular"])


def test_source_is_prefixed():
    e = ModelError("arm.body[2].s_hat_S", "axis has zero length").with_source("scenario.toml")
    assert str(e) == "scenario.toml: arm.body[2].s_hat_S: axis has zero length"


def test_a_value_checked_once_is_still_checked_where_it_differs():
    """The checks remember the values they passed (a campaign rebuilds the
    same bodies in every run): a value that passed, built again elsewhere,
    passes without a second look, and a failing value fails, naming its
    place, however often it comes, even right after its passing neighbour."""
    good = _body(where="arm.body[1]")
    hub = Hub(10.0, np.diag([3.0, 4.0, 5.0]))
    Model(hub, [Chain("arm", [good])])
    for k in range(1, 3):
        again = _body(where=f"arm.body[{k}]")
        assert np.array_equal(again.I_Sc_S, good.I_Sc_S)
        _raises(lambda: _body(s_hat_S=[0.0, 0.6, 0.8 + 1e-6], where=f"arm.body[{k}]"),
                f"arm.body[{k}].s_hat_S", ["not a unit vector"])
        _raises(lambda: _body(I_Sc_S=np.diag([1.0, 1.0, 2.0 + 1e-6]), where=f"arm.body[{k}]"),
                f"arm.body[{k}].I_Sc_S", ["triangle inequality"])
        # the same chain geometry with its only mass gone is singular, every time
        massless = _body(mass=0.0, I_Sc_S=np.zeros((3, 3)), where=f"arm.body[{k}]")
        _raises(lambda: Model(hub, [Chain("arm", [massless])]), f"arm.body[{k}]", ["singular"])
        Model(hub, [Chain("arm", [good])])
