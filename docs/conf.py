"""Sphinx configuration of the manual (``make docs``: build/docs/index.html).

The pages are Markdown, read by MyST-Parser; the library reference
(``api/index.rst``) is autodoc of the front door, ``eps_ros.dynamics.__all__``,
with napoleon for the numpy-style sections.  Nitpicky, and ``make docs`` turns
warnings into errors: a link to a page or heading that does not exist, or a
reference that does not resolve, fails the build.
"""

project = "eps_ros"
author = "eps_ros maintainers"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon"]
root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
html_theme = "alabaster"
# the interface tables have long cells: a wider page than the theme's 940 px
html_theme_options = {"page_width": "1280px", "body_max_width": "none"}
# GitHub's heading anchors (docs/paper.md links to #the-friction-sleighs-polynomial-34),
# so a link works on GitHub and in the site alike
myst_heading_anchors = 3
suppress_warnings = []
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
    ("py:class", r"(numpy|np|os|scipy|concurrent)\..*"),
    ("py:class", r"(int|float|str|bool|dict|list|tuple|object|type|callable|None)"),
    ("py:class", r"(array_like|optional|sequence|of|or)"),
    ("py:class", r"(SteadyLines|HalfLine|DescriptionError)"),
]
