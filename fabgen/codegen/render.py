"""Rendering of the jinja2 templates in ``templates/`` with a manifest dict as the context.

Each template renders one file of the build folder; the output name is given by :data:`OUTPUTS`. Templates
see the manifest (see :mod:`.manifest`) and a few filters for C literals.

The templates folder lives at the repository root (``templates/``, next to the ``fabgen`` package); an
installation that is not editable must ship it (package data) or set ``FABGEN_TEMPLATES`` to its path.
"""

from __future__ import annotations

import json
import math
import re
import textwrap
from pathlib import Path
from typing import Any, Callable

import jinja2

from ..bases import BASE_KINDS, base_type
from ..sources import templates_dir
from ..world import KINDS

#: template file -> output file name (``{name}`` is the planner name)
OUTPUTS: dict[str, str] = {
    "planner.h.j2": "{name}.h",
    "planner.c.j2": "{name}.c",
    "planner_traits.hpp.j2": "{name}_traits.hpp",
    "CMakeLists.txt.j2": "CMakeLists.txt",
    "sources.cmake.j2": "{name}_sources.cmake",
    "Config.cmake.j2": "{name}Config.cmake",
}


def c_double(v: float) -> str:
    """A C double literal that reads back to exactly ``v``."""
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{v} has no C literal; a finite value is needed here")
    s = repr(v)
    return s if any(c in s for c in ".en") else s + ".0"


def c_double_or(v: float | None, alt: str) -> str:
    return alt if v is None else c_double(v)


def cpp_limit(v: float | None, sign: str = "") -> str:
    """A C++ double for a joint limit; ``None`` (unbounded) becomes +-infinity."""
    return f"{sign}std::numeric_limits<double>::infinity()" if v is None else c_double(v)


def c_string(s: str) -> str:
    """A C string literal (JSON escaping is valid C for the characters a name can hold)."""
    return json.dumps(str(s))


def sentence(s: str) -> str:
    """First letter upper case, the rest untouched (``capitalize`` would lower-case NaN and NULL)."""
    return s[:1].upper() + s[1:]


def param_value(v: float, param: dict[str, Any]) -> str:
    """A parameter value for documentation: whole numbers for integer parameters, else :func:`c_double`."""
    return str(int(round(v))) if param["type"] == "int" else c_double(v)


#: the width of the comment lines that :func:`comment` wraps
COMMENT_WIDTH = 115


def comment(text: str, width: int = COMMENT_WIDTH) -> str:
    """``text`` as the lines of a C block comment (`` * `` in front), for a ``{% filter comment %}`` block:
    paragraphs (separated by blank lines) are re-wrapped to ``width`` columns, lines that start with 4 spaces
    (formulas, code) are kept as they are, blank lines become `` *``, and ``~`` is a space that no line breaks at
    (``dq/dt~=~J_nh(q)~u``). Generated names have any length, so sentences that hold them are wrapped here, not
    in the template."""
    out: list[str] = []
    for para in re.split(r"\n\s*\n", text.strip("\n")):
        lines = para.split("\n")
        if out:
            out.append(" *")
        if all(line.startswith("    ") for line in lines):
            out += [f" * {line}".rstrip() for line in lines]
        else:
            words = " ".join(line.strip() for line in lines)
            out += [f" * {line}".replace("~", " ") for line in textwrap.wrap(words, width - 3, break_long_words=False,
                                                                            break_on_hyphens=False)]
    return "\n".join(out)


FILTERS: dict[str, Callable[..., Any]] = {"c_double": c_double, "c_double_or": c_double_or,
                                          "cpp_limit": cpp_limit, "c_string": c_string, "sentence": sentence,
                                          "param_value": param_value, "comment": comment}


@jinja2.pass_context
def render(context: jinja2.runtime.Context, text: str) -> str:
    """``text`` (a jinja snippet a strategy owns, e.g. a base type's header text) rendered with the variables of
    the template that renders it."""
    return context.environment.from_string(text).render(context.get_all())


def environment(directory: Path | None = None) -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(directory or templates_dir())),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             autoescape=False)
    env.filters.update(FILTERS)
    # the world kinds by port and the base types by name: what a template needs of them beyond the manifest's
    # data (the fuzzer's C, a base type's header text)
    env.globals["kinds"] = {k.port: k for k in KINDS}
    env.globals["base_types"] = {name: base_type(name) for name in BASE_KINDS}
    env.filters["render"] = render
    return env


def render_template(template: str, context: dict[str, Any], env: jinja2.Environment | None = None) -> str:
    """Render one template with ``context`` (a manifest dict)."""
    env = env or environment()
    return env.get_template(template).render(**context)


def render_cpp_world(env: jinja2.Environment | None = None) -> str:
    """The C++ world types of ``cpp_runtime/include/fabgen/world.hpp``: one struct per world kind and the
    ``fabgen::World`` of views (``templates/world.hpp.j2``, from :data:`fabgen.world.KINDS`)."""
    return render_template("world.hpp.j2", {"kinds": KINDS}, env)


def render_all(manifest: dict[str, Any], out_dir: Path) -> dict[str, Path]:
    """Render every template of :data:`OUTPUTS` into ``out_dir``; returns {template: written path}."""
    env = environment()
    written = {}
    for template, out_name in OUTPUTS.items():
        path = out_dir / out_name.format(name=manifest["name"])
        path.write_text(render_template(template, manifest, env))
        written[template] = path
    return written
