"""Sphinx configuration of the library reference (``make docs``: build/docs/index.html).

autodoc reads the docstrings of the front door, ``eps_ros.dynamics.__all__``;
napoleon reads their numpy-style sections.  Nitpicky: a reference that does not
resolve is a warning, and ``make docs`` turns warnings into errors.
"""

project = "eps_ros"
author = "eps_ros maintainers"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
root_doc = "index"
exclude_patterns = ["_build"]
html_theme = "alabaster"
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the docstrings say the types, with units
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True            # Attributes as fields: properties keep their own entry
nitpicky = True
# types named in prose (numpy, the standard library, phrases like "array_like"):
# no intersphinx here (no network on the build machines), so they are not links
nitpick_ignore_regex = [
    ("py:class", r"(numpy|np|os|scipy)\..*"),
    ("py:class", r"(int|float|str|bool|dict|list|tuple|object|type|callable|None)"),
    ("py:class", r"(array_like|optional|sequence|of|or)"),
    ("py:class", r"(SteadyLines|HalfLine|DescriptionError)"),
]
