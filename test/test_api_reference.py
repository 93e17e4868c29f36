"""The library's front door: every public name documented, the reference builds clean.

The reference is built with the rest of the manual by ``test_docs.py`` (Sphinx in
nitpicky mode with warnings as errors), which also checks that every name here has
its entry.
"""

import inspect
import subprocess
import sys

import pytest

from eps_ros import dynamics as eps

#: Where a front-door name has an equation of the paper, its docstring cites it.
CITES = {"EPSSystem": "(1.3)", "LieAlgebra": "(1.1)", "trajectory": "(4.1)",
         "ensemble": "(4.1)", "steady_motions": "(4.3)", "SLSM": "(4.7)",
         "SteadySet": "Theorem 3", "Trajectory": "(1.5)", "catalog_model": "1.6",
         "describe": "(4.6)", "Model": "2.5_12", "Simulation": "(4.1)"}


def test_the_front_door_names_only_documented_objects():
    assert len(eps.__all__) == len(set(eps.__all__)) >= 15
    for name in eps.__all__:
        obj = getattr(eps, name)
        doc = inspect.getdoc(obj)
        assert doc and len(doc.splitlines()) >= 3, f"{name} has no real docstring"
        if inspect.isfunction(obj):
            takes = [p for p in inspect.signature(obj).parameters if p != "self"]
            if takes:
                assert "Parameters\n----------" in doc, name
                for parameter in takes:
                    assert f"{parameter} :" in doc or f", {parameter}" in doc, (name, parameter)
            assert "Returns\n-------" in doc, name
        elif inspect.isclass(obj) and not issubclass(obj, Exception):
            assert "Parameters\n----------" in doc or "Attributes\n----------" in doc, name


@pytest.mark.parametrize("name,citation", sorted(CITES.items()))
def test_each_name_cites_its_equation(name, citation):
    assert citation in inspect.getdoc(getattr(eps, name))


def test_the_library_imports_neither_ros_nor_rerun():
    out = subprocess.run([sys.executable, "-c", "import sys; from eps_ros import dynamics; "
                          "print(sorted(m for m in sys.modules if m.split('.')[0] in "
                          "('rclpy', 'rerun', 'matplotlib')))"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
