"""Sphinx configuration of the documentation site (``make docs``: warnings are errors).

The env pages are written from the env classes' docstrings at build time (as
Gymnasium's site does), so the site and ``help(R1Env)`` never disagree."""
from __future__ import annotations

import inspect
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

project = "lm_envs"
author = "lm_envs contributors"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.viewcode"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
# maintainer documents stay files of the repository (they link into the source tree)
exclude_patterns = ["_build", "architecture.md", "experiments.md", "decisions", "README.md"]
html_theme = "furo"
html_title = "lm_envs"
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {}
napoleon_google_docstring = True
suppress_warnings = ["myst.header"]   # the env docstrings start at "##" (Gymnasium's layout)

ENV_PAGES = {"r1": ("R1Env", "LMRobot-R1-v0", "r1.png"), "r2": ("R2Env", "LMRobot-R2-v0", "r2.png"),
             "r3": ("R3Env", "LMRobot-R3-v0", "r3.png")}
GIF_COMMAND = "lm-envs oracle --env {env_id} --method dynamic --episodes 1 --video docs/{page}_dynamic.gif"


def write_env_pages(app) -> None:
    """docs/envs/<robot>.md from the docstring of each env class."""
    import lm_envs
    for page, (cls, env_id, picture) in ENV_PAGES.items():
        doc = inspect.cleandoc(getattr(lm_envs, cls).__doc__)
        gif = GIF_COMMAND.format(env_id=env_id, page=page)
        text = (f"# {env_id}\n\n![{cls}](../{picture})\n\n`gym.make(\"{env_id}\")` (class `lm_envs.{cls}`; "
                f"the same env with circles: `{env_id.replace('-v0', '-Obstacles-v0')}`).\n\n"
                f"![The dynamic oracle on reset(seed=0)](../{page}_dynamic.gif)\n\n"
                f"The dynamic oracle on `reset(seed=0)` (`{gif}`).\n\n"
                f"<!-- written by docs/conf.py from lm_envs.{cls}.__doc__: edit the docstring -->\n\n{doc}\n")
        path = os.path.join(HERE, "envs", f"{page}.md")
        if not os.path.exists(path) or open(path).read() != text:
            with open(path, "w") as fh:
                fh.write(text)


def plain_docstring(app, what, name, obj, options, lines) -> None:
    """The code's docstrings use |x| for magnitudes and * in units (N*m): not RST markup.
    A docstring without napoleon sections is shown as it is written (a literal block)."""
    text = "\n".join(lines)
    if any(h in text for h in ("Args:", "Returns:", "Raises:")):
        lines[:] = [ln.replace("|", "\\|").replace("*", "\\*") for ln in lines]
    elif text.strip():
        first, _, rest = text.strip().partition("\n\n")
        lines[:] = [first.replace("|", "\\|").replace("*", "\\*").replace("`", ""), ""] + (
            ["::", ""] + ["    " + ln for ln in rest.splitlines()] if rest.strip() else [])


def setup(app) -> None:
    app.connect("builder-inited", write_env_pages)
    app.connect("autodoc-process-docstring", plain_docstring)
