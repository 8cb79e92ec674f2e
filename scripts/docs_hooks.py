"""MkDocs hooks of the documentation site (``hooks:`` in mkdocs.yml).

What they generate at build time, so that nothing is written twice:

- **The API reference.** :func:`public_modules` walks the packages ``smcspo_gym`` and ``agents``
  on disk and lists every public module: a name starting with ``_`` is private, and a module
  that is only a deprecated alias of another (its file calls ``smcspo_gym._deprecated.alias``,
  or its docstring begins with "Deprecated") is skipped. Each gets a page ``api/<dotted
  path>.md`` holding ``::: module`` for mkdocstrings, and the nav entry ``api/index.md`` becomes
  a section with one page per module, nested by package. A module that is added, moved or
  removed needs no edit here or in mkdocs.yml.
- **The env options table**, from ``smcspo_gym.envs.options.OPTIONS``: the line
  ``<!-- generated: options -->`` of a page is replaced by it.
- **The envs table**, from every registered env whose entry point is in ``smcspo_gym``:
  ``<!-- generated: envs -->``.
- **The home page** is README.md (``<!-- generated: readme -->``), its links into ``docs/``
  rewritten for the site: one source for both.
- **Units in docstrings.** ``N*m`` renders as N·m, not as the start of italics
  (:class:`UnitStars`, a griffe extension named in mkdocs.yml).
- **Cross-references in docstrings.** The docstrings use Sphinx roles (``:class:`X```); in the
  rendered HTML each becomes a link to X's API entry where mkdocs-autorefs knows it, else
  plain code.

Run from the repository's top folder (where mkdocs.yml is), as ``mkdocs build``.
"""

from __future__ import annotations

import ast
import os
import re
from typing import Any

PACKAGES = ("smcspo_gym", "agents")
API_INDEX = "api/index.md"
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ------------------------------------------------------------------------------ the modules


def _docstring(path: str) -> str:
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=path)
    return ast.get_docstring(tree) or ""


def is_deprecated_alias(path: str) -> bool:
    """Whether the module file ``path`` only aliases another module (kept for old imports)."""
    with open(path, encoding="utf-8") as f:
        source = f.read()
    if re.search(r"^\s*from smcspo_gym\._deprecated import alias\b", source, re.M):
        return True
    return _docstring(path).lstrip().lower().startswith("deprecated")


def public_modules(root: str = _ROOT) -> list[tuple[str, str]]:
    """The public modules of :data:`PACKAGES` under ``root``, as ``(dotted name, file)``.

    A package is listed by its ``__init__.py``; private names (``_x``) and deprecated alias
    modules are left out, and so is everything under a private or non-package folder.
    """
    found: list[tuple[str, str]] = []
    for package in PACKAGES:
        top = os.path.join(root, package)
        for folder, dirs, files in os.walk(top):
            rel = os.path.relpath(folder, root).split(os.sep)
            if any(part.startswith("_") for part in rel) or "__init__.py" not in files:
                dirs[:] = []
                continue
            dirs.sort()
            dotted = ".".join(rel)
            init = os.path.join(folder, "__init__.py")
            if not is_deprecated_alias(init):
                found.append((dotted, init))
            for name in sorted(files):
                if not name.endswith(".py") or name.startswith("_"):
                    continue
                path = os.path.join(folder, name)
                if not is_deprecated_alias(path):
                    found.append((f"{dotted}.{name[:-3]}", path))
    return sorted(found)


def is_package(path: str) -> bool:
    """Whether ``path`` is a package's ``__init__.py``."""
    return os.path.basename(path) == "__init__.py"


def page_uri(module: str, path: str) -> str:
    """The API page of ``module``: ``api/a/b/index.md`` for a package, ``api/a/b/c.md`` else."""
    parts = ["api", *module.split(".")]
    return "/".join([*parts, "index"] if is_package(path) else parts) + ".md"


def summary(path: str) -> str:
    """The first line of a module's docstring, for the API index."""
    doc = _docstring(path).strip().splitlines()
    return doc[0].strip() if doc else ""


def defined_names(path: str) -> list[str]:
    """The public names a module file defines itself (not those it imports), in source order.

    Its API page documents only these, so that a name re-exported by a package (``from
    agents.controllers import SMCSPO`` in ``agents/__init__.py``) is documented once, at home.
    """
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=path)
    names: list[str] = []

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.append(node.name)
            elif isinstance(node, ast.Assign):
                names.extend(t.id for t in node.targets if isinstance(t, ast.Name))
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                names.append(node.target.id)
            elif isinstance(node, ast.If):
                visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
                for handler in node.handlers:
                    visit(handler.body)

    visit(tree.body)
    seen: dict[str, None] = {}
    for name in names:
        if not name.startswith("_"):
            seen.setdefault(name, None)
    return list(seen)


def page_markdown(module: str, path: str) -> str:
    """The Markdown of one API page: a title and mkdocstrings' ``::: module``."""
    names = defined_names(path)
    members = "".join(f"\n        - {n}" for n in names) if names else " false"
    return (
        f"# `{module}`\n\n::: {module}\n    options:\n      show_submodules: false\n"
        f"      members:{members}\n"
    )


def index_markdown(modules: list[tuple[str, str]]) -> str:
    """The API reference's index page: every public module with its one-line summary."""
    lines = [
        "# API reference",
        "",
        "Generated from the docstrings at build time (mkdocstrings, Google style): one page per",
        "public module of `smcspo_gym` and `agents`. Private modules (`_name`) and the deprecated",
        "module paths that are kept only for old imports are not listed.",
        "",
        "| module | what it is |",
        "|---|---|",
    ]
    for module, path in modules:
        rel = page_uri(module, path)[len("api/") :]
        text = summary(path).replace("|", "\\|")
        lines.append(f"| [`{module}`]({rel}) | {text} |")
    return "\n".join(lines) + "\n"


def nav_section(modules: list[tuple[str, str]]) -> list[Any]:
    """The nav of the API reference: the index, then the packages, nested, one page a module."""
    tree: dict[str, Any] = {}
    for module, path in modules:
        node = tree
        parts = module.split(".")
        for part in parts[:-1] if not is_package(path) else parts:
            node = node.setdefault(part, {})
        if is_package(path):
            node["__page__"] = page_uri(module, path)
        else:
            node[parts[-1]] = page_uri(module, path)

    def entries(node: dict[str, Any], prefix: str) -> list[Any]:
        out: list[Any] = []
        if "__page__" in node:
            out.append({prefix: node["__page__"]})
        for key, value in node.items():
            if key == "__page__":
                continue
            name = f"{prefix}.{key}" if prefix else key
            if isinstance(value, dict):
                out.append({name: entries(value, name)})
            else:
                out.append({key: value})
        return out

    return [{"Overview": API_INDEX}, *entries(tree, "")]


# ------------------------------------------------------------------------------ the tables


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|")


def options_table() -> str:
    """The Markdown table of every env option, from ``smcspo_gym.envs.options.OPTIONS``."""
    from smcspo_gym.envs.options import OPTIONS

    lines = [
        "| option | type | default | unit | range | `reset(options=)` | `--set` | what it does |",
        "|---|---|---|---|---|:-:|:-:|---|",
    ]
    for o in OPTIONS.values():
        default = "the arm's (see the envs table)" if o.default == "robot" else f"`{o.default}`"
        accepted = getattr(o, "range", "")  # the values accepted, where OPTIONS states them
        lines.append(
            f"| `{o.name}` | `{_cell(o.type)}` | {_cell(default)} | {_cell(o.unit)} | "
            f"{_cell(accepted)} | {'yes' if o.reset else ''} | {'yes' if o.cli else ''} | "
            f"{_cell(o.doc)} |"
        )
    return "\n".join(lines) + "\n"


def _fmt(values: Any) -> str:
    if values is None:
        return "ideal (none)"
    if isinstance(values, (list, tuple)):
        return ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values)
    return f"{values:g}" if isinstance(values, float) else str(values)


def envs_table() -> str:
    """The Markdown table of the registered envs of this package, read from each made env."""
    import gymnasium as gym

    import smcspo_gym  # noqa: F401  (registers the ids)

    ids = [
        env_id
        for env_id, spec in gym.registry.items()
        if isinstance(spec.entry_point, str) and spec.entry_point.startswith("smcspo_gym")
    ]
    rows: dict[str, list[str]] = {
        "joints": [],
        "control / physics rate (Hz)": [],
        "torque limits (N·m)": [],
        "encoder (counts per motor rev)": [],
        "Coulomb friction by default": [],
        "gravity": [],
        "nominal models (`nominal=`)": [],
        "observation / action size": [],
        "steps per default episode": [],
    }
    for env_id in ids:
        env = gym.make(env_id)
        try:
            u = env.unwrapped
            robot = getattr(u, "spec_robot", None)
            joints = getattr(robot, "joint_names", ())
            rows["joints"].append(f"{len(joints)}" if joints else "–")
            rows["control / physics rate (Hz)"].append(
                f"{_fmt(getattr(u, 'control_hz', '–'))} / {_fmt(getattr(u, 'physics_hz', '–'))}"
            )
            limit = getattr(u, "torque_limit", None)
            rows["torque limits (N·m)"].append(
                ", ".join(f"±{float(x):g}" for x in limit) if limit is not None else "–"
            )
            rows["encoder (counts per motor rev)"].append(
                _fmt(getattr(robot, "encoder_counts", None))
            )
            coulomb = getattr(robot, "coulomb_default", None)
            rows["Coulomb friction by default"].append("yes" if coulomb else "no")
            gravity = getattr(robot, "gravity_default", None)
            rows["gravity"].append("on" if gravity else "off")
            rows["nominal models (`nominal=`)"].append(
                ", ".join(f"`{k}`" for k in getattr(u, "nominal_models", {}))
            )
            rows["observation / action size"].append(
                f"{env.observation_space.shape[0]} / {env.action_space.shape[0]}"
            )
            rows["steps per default episode"].append(str(env.spec.max_episode_steps))
        finally:
            env.close()
    head = "| | " + " | ".join(f"`{i}`" for i in ids) + " |"
    lines = [head, "|---|" + "---|" * len(ids)]
    lines += [f"| {k} | " + " | ".join(v) + " |" for k, v in rows.items()]
    return "\n".join(lines) + "\n"


def readme() -> str:
    """README.md as the site's home page: its links into ``docs/`` made relative to ``docs/``."""
    with open(os.path.join(_ROOT, "README.md"), encoding="utf-8") as f:
        text = f.read()
    text = re.sub(r"\]\(docs/", "](", text)
    text = text.replace("](CHANGELOG.md)", "](changelog.md)")
    return re.sub(r"\[([^\]]+)\]\(LICENSE\)", r"\1 (the `LICENSE` file)", text)


GENERATED = {"options": options_table, "envs": envs_table, "readme": readme}
_MARKER = re.compile(r"^<!-- generated: (\w+) -->$", re.M)


def expand_markers(markdown: str) -> str:
    """Replace each ``<!-- generated: NAME -->`` line by the table :data:`GENERATED` makes."""

    def replace(match: re.Match[str]) -> str:
        name = match.group(1)
        if name not in GENERATED:
            raise ValueError(f"unknown generated table {name!r}; known: {sorted(GENERATED)}")
        return GENERATED[name]()

    return _MARKER.sub(replace, markdown)


# Sphinx roles in rendered docstrings: ":class:<code>~a.b.C</code>" and the like.
_ROLE = re.compile(
    r":(?:py:)?(?:mod|class|func|meth|attr|data|exc|obj|const):<code>(~?)([\w.]+)</code>"
)


def sphinx_roles_to_links(html: str) -> str:
    """Turn the Sphinx roles of rendered docstrings into optional autorefs (code if unknown)."""

    def replace(match: re.Match[str]) -> str:
        short, target = match.group(1), match.group(2)
        title = target.rsplit(".", 1)[-1] if short else target
        return f'<autoref identifier="{target}" optional><code>{title}</code></autoref>'

    return _ROLE.sub(replace, html)


# ------------------------------------------------------------------------------ griffe

_UNIT = re.compile(r"(?<=\w)\*(?=\w)")
_CODE_SPAN = re.compile(r"(`+).*?\1", re.S)


def plain_unit_stars(text: str) -> str:
    """``N*m`` -> ``N·m`` outside code spans: in Markdown two such stars would start italics."""
    out, last = [], 0
    for match in _CODE_SPAN.finditer(text):
        out.append(_UNIT.sub("·", text[last : match.start()]))
        out.append(match.group(0))
        last = match.end()
    out.append(_UNIT.sub("·", text[last:]))
    return "".join(out)


try:
    import griffe
except ImportError:  # pragma: no cover - only the build needs griffe
    griffe = None  # type: ignore[assignment]
else:

    class UnitStars(griffe.Extension):
        """A griffe extension (mkdocs.yml): the docstrings' units render as written."""

        def on_instance(self, *, obj: Any, **kwargs: Any) -> None:
            """Rewrite the unit stars of each object's docstring for rendering."""
            if obj.docstring is not None:
                obj.docstring.value = plain_unit_stars(obj.docstring.value)


# ------------------------------------------------------------------------------ MkDocs events


def on_config(config: Any) -> Any:
    """Put the generated API pages into the nav where it names ``api/index.md``."""
    modules = public_modules()
    section = nav_section(modules)
    nav = config.get("nav")
    if nav is None:
        return config
    for i, item in enumerate(nav):
        if isinstance(item, dict):
            (title, value), *_ = item.items()
            if value == API_INDEX:
                nav[i] = {title: section}
                break
    else:
        nav.append({"API reference": section})
    return config


def on_files(files: Any, config: Any) -> Any:
    """Add one generated page per public module, and the API index."""
    from mkdocs.structure.files import File

    modules = public_modules()
    files.append(File.generated(config, API_INDEX, content=index_markdown(modules)))
    for module, path in modules:
        files.append(
            File.generated(config, page_uri(module, path), content=page_markdown(module, path))
        )
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Expand the generated-table markers."""
    return expand_markers(markdown)


def on_page_content(html: str, page: Any, config: Any, files: Any) -> str:
    """Link the Sphinx roles of the rendered docstrings."""
    return sphinx_roles_to_links(html)
