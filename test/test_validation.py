"""Bad models and values get an error that names the problem; nothing crashes."""

import numpy as np
import pytest
import yaml

from eps_ros.dynamics import catalog
from eps_ros.dynamics.errors import ModelError
from eps_ros.dynamics.simulation import Simulation


@pytest.mark.parametrize("params,message", [
    ({"suslov.inertia": [1, 0, 0, 0, -1, 0, 0, 0, 1]}, "positive definite"),
    ({"suslov.inertia": [1, 2, 0, 0, 1, 0, 0, 0, 1]}, "symmetric"),
    ({"suslov.inertia": [1, 0, 0, 0, 1, 0, 0, 0]}, "9 values"),
    ({"suslov.inertia": [1, 0, 0, 0, float("nan"), 0, 0, 0, 1]}, "NaN"),
    ({"suslov.constraint": [0, 0, 0]}, "nonzero"),
    ({"suslov.constraint": [0, 1]}, "3 values"),
    ({"system": "sleigh"}, "allowed: suslov, chaplygin_sleigh"),
    ({"system": "chaplygin_sleigh", "sleigh.mass": 0.0}, "sleigh.mass must be in \\(0, 1e6\\]"),
    ({"system": "caratheodory_sleigh", "sleigh.friction": -1.0},
     "sleigh.friction must be in \\[0, 1e6\\]"),
    ({"system": "chaplygin_sleigh", "sleigh.xi": float("inf")}, "sleigh.xi must be in"),
    ({"system": "chaplygin_sleigh", "sleigh.mass": 1e308}, "sleigh.mass must be in"),
    ({"suslov.inertia": [1e308, 0, 0, 0, 1e308, 0, 0, 0, 1e308]}, "<= 1e\\+12"),
    ({"euler_top.inertia": [1e-9, 0, 0, 0, 1, 0, 0, 0, 1e4], "system": "euler_top"},
     "ill-conditioned"),
    ({"system": "suslov_son", "suslov_son.n": 12}, "3..8"),
    ({"system": "suslov_son", "suslov_son.mass_tensor": [1, 0, 0, 1]}, "16 values"),
    ({"system": "custom"}, "custom.file"),
    ({"bogus": 1}, "unknown parameters"),
])
def test_bad_parameters(params, message):
    with pytest.raises(ModelError, match=message):
        catalog.build(params)


def test_bad_method_and_initial_omega():
    model = catalog.build({})
    with pytest.raises(ModelError, match="allowed: \\['gauss4', 'gauss6', 'rk4', 'rk8'\\]"):
        Simulation(model, method="euler")
    with pytest.raises(ModelError, match="n = 3 values"):
        Simulation(model, initial_omega=[1.0, 2.0])
    sim = Simulation(model)
    before = sim.z.copy()
    for bad in ([1.0], [np.nan, 0, 0], [np.inf, 0, 0], "abc"):
        with pytest.raises(ModelError):
            sim.perturb(bad)
    np.testing.assert_array_equal(sim.z, before)   # state untouched


def write(tmp_path, doc):
    path = tmp_path / "sys.yaml"
    path.write_text(yaml.safe_dump(doc) if not isinstance(doc, str) else doc)
    return str(path)


GOOD = {
    "structure_constants": [[[0, 0, 0], [0, 0, 1], [0, 0, 0]],
                            [[0, 0, -1], [0, 0, 0], [0, 0, 0]],
                            [[0, 0, 0], [0, 0, 0], [0, 0, 0]]],
    "inertia": [[2, 0.3, 0.5], [0.3, 1, 0.2], [0.5, 0.2, 1.5]],
    "constraints": [[0, 1, 1]],
}


def test_custom_file_good_and_basis_form(tmp_path):
    sysm = catalog.build({"system": "custom", "custom.file": write(tmp_path, GOOD)}).system
    assert (sysm.n, sysm.p) == (3, 2)
    # the same algebra given by matrices: Heisenberg as strictly upper triangular 3x3
    e1 = np.zeros((3, 3))
    e1[0, 1] = 1
    e2 = np.zeros((3, 3))
    e2[1, 2] = 1
    e3 = np.zeros((3, 3))
    e3[0, 2] = 1
    doc = dict(GOOD)
    del doc["structure_constants"]
    doc["basis"] = [e1.tolist(), e2.tolist(), e3.tolist()]
    other = catalog.build({"system": "custom", "custom.file": write(tmp_path, doc)})
    np.testing.assert_allclose(other.system.algebra.c, sysm.algebra.c, atol=1e-15)
    assert other.group == "matrix"


@pytest.mark.parametrize("change,message", [
    ({"inertia": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}, "positive definite"),
    ({"constraints": [[0, 0, 0]]}, "row 0 is zero"),
    ({"constraints": [[0, 1, 1], [0, 2, 2]]}, "linearly dependent"),
    ({"constraints": [[0, 1]]}, "3 entries"),
    ({"inertia": [[1, 0], [0, 1]]}, "9 entries"),
    ({"dissipation": [[-1, 0, 0], [0, 0, 0], [0, 0, 0]]}, "positive semidefinite"),
    # [e1, e2] = e1, [e2, e3] = e2, [e3, e1] = e3: antisymmetric, not Jacobi
    ({"structure_constants": [[[0, 0, 0], [1, 0, 0], [0, 0, -1]],
                              [[-1, 0, 0], [0, 0, 0], [0, 1, 0]],
                              [[0, 0, 1], [0, -1, 0], [0, 0, 0]]]}, "Jacobi"),
    ({"labels": ["a", "b"]}, "3 labels"),
    ({"color": "red"}, "unknown keys"),
    ({"inertia": [[1, 0, 0], [0, "x", 0], [0, 0, 1]]}, "numbers"),
])
def test_bad_custom_files(tmp_path, change, message):
    doc = dict(GOOD)
    doc.update(change)
    path = write(tmp_path, doc)
    with pytest.raises(ModelError, match=message) as err:
        catalog.build({"system": "custom", "custom.file": path})
    assert path in str(err.value)


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(ModelError, match="cannot be read"):
        catalog.build({"system": "custom", "custom.file": str(tmp_path / "missing.yaml")})
    with pytest.raises(ModelError, match="not valid YAML"):
        catalog.build({"system": "custom", "custom.file": write(tmp_path, "a: [1, 2")})
