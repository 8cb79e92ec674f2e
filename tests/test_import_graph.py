"""The import drawing of smcspo_gym and agents: no circle, the lower layers never import the higher.

Every ``import`` of a ``smcspo_gym`` or ``agents`` module in the two packages' source is an edge,
also one inside a function (a lazy import is still a dependency). The deprecated old paths
(``smcspo_gym.training``, ...) are no files: ``smcspo_gym/_deprecated.py`` serves them from one
table through ``importlib``, and they are not edges.
"""

from __future__ import annotations

import ast
from pathlib import Path

import agents
import smcspo_gym

ROOT = Path(smcspo_gym.__file__).parent
#: The two top-level packages whose modules make the graph.
ROOTS = (ROOT, Path(agents.__file__).parent)
TOPS = tuple(root.name for root in ROOTS)
#: Layers that must not import the higher ones.
LOWER = ("smcspo_gym.sim", "smcspo_gym.envs", "smcspo_gym.episodes", "smcspo_gym.io")
HIGHER = (
    "smcspo_gym.evaluation",
    "smcspo_gym.rl",
    "smcspo_gym.cli",
    "smcspo_gym.bench",
    "smcspo_gym.benchmark",
)
#: The layers of docs/architecture.md, lowest first: a module imports only its own layer and
#: those before it. ``smcspo_gym`` itself (``ENV_IDS``, the registration) sits with the envs.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("agents",),
    ("smcspo_gym.io", "smcspo_gym._deprecated"),
    ("smcspo_gym.sim",),
    ("smcspo_gym.envs", "smcspo_gym"),
    ("smcspo_gym.agent_names", "smcspo_gym.factories"),
    ("smcspo_gym.episodes",),
    ("smcspo_gym.evaluation",),
    ("smcspo_gym.rl",),
    ("smcspo_gym.sweep",),
    ("smcspo_gym.bench",),
    ("smcspo_gym.benchmark",),
    ("smcspo_gym.cli",),
)


def _modules() -> dict[str, Path]:
    """The packages' modules: their ``.py`` files and compiled extensions (``_substeps``)."""
    found = {}
    for root in ROOTS:
        for path in [*root.rglob("*.so"), *root.rglob("*.c")]:  # built or not
            parts = (*path.relative_to(root.parent).parent.parts, path.name.split(".")[0])
            found[".".join(parts)] = path
        for path in root.rglob("*.py"):
            parts = path.relative_to(root.parent).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def _target(name: str, modules: dict[str, Path]) -> str | None:
    """The module an imported dotted name refers to (a module, or the package holding it)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _imported_names(module: str, path: Path) -> list[str]:
    """Every dotted name ``module`` imports, relative imports resolved, lazy ones included."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            found += [f"{base}.{a.name}" for a in node.names]
    return found


def external_imports() -> dict[str, set[str]]:
    """``module -> the top-level names of everything it imports`` (``numpy``, ``pybullet``...)."""
    return {
        module: {name.split(".")[0] for name in _imported_names(module, path)}
        for module, path in _modules().items()
        if path.suffix == ".py"
    }


def import_graph() -> dict[str, set[str]]:
    """``module -> the smcspo_gym and agents modules it imports``."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        if path.suffix != ".py":
            continue
        for name in _imported_names(module, path):
            if name.split(".")[0] not in TOPS:
                continue
            target = _target(name, modules)
            if target is not None and target != module:
                graph[module].add(target)
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle, as a list of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def _in(module: str, layers: tuple[str, ...]) -> bool:
    return any(module == layer or module.startswith(layer + ".") for layer in layers)


def test_the_graph_sees_known_edges_lazy_ones_included() -> None:
    graph = import_graph()
    assert "smcspo_gym.episodes" in graph["smcspo_gym.evaluation.run"]
    assert "smcspo_gym.episodes" in graph["smcspo_gym.rl.evaluate"]
    # a lazy import inside a function: rl.bases builds smcspo-ff from evaluation.calibration
    assert "smcspo_gym.evaluation.calibration" in graph["smcspo_gym.rl.bases"]
    assert "smcspo_gym.rl.policies" in graph["smcspo_gym.sweep.agent_specs"]


def test_the_cycle_finder_finds_a_circle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_the_graph_covers_agents_and_its_lazy_imports() -> None:
    graph = import_graph()
    assert {"agents", "agents.controllers", "agents.observers.linear"} <= set(graph)
    assert "agents.observers.base" in graph["agents.observers.analysis"]
    assert "agents.observers" in graph["agents.controllers"]  # `from agents import observers`
    assert "agents" in graph["smcspo_gym.envs.wrappers"]  # a lazy `from agents import SMCSPO`


def test_the_package_has_no_import_circle() -> None:
    assert _cycle(import_graph()) is None


def test_agents_has_no_import_circle_among_its_own_modules() -> None:
    graph = import_graph()
    own = {
        m: {t for t in ts if _in(t, ("agents",))} for m, ts in graph.items() if _in(m, ("agents",))
    }
    assert len(own) >= 8
    assert _cycle(own) is None


def test_agents_imports_neither_pybullet_nor_smcspo_gym() -> None:
    imports = external_imports()
    agents_modules = [m for m in imports if _in(m, ("agents",))]
    assert "agents.observers.sliding" in agents_modules
    assert "numpy" in imports["agents.observers.sliding"]  # the scan sees third-party imports
    wrong = sorted(
        (m, top) for m in agents_modules for top in imports[m] & {"pybullet", "smcspo_gym"}
    )
    assert wrong == []


def test_the_rl_modules_have_no_circle_among_them() -> None:
    graph = import_graph()
    rl = {m: {t for t in ts if t.startswith("smcspo_gym.rl.")} for m, ts in graph.items()}
    rl = {m: ts for m, ts in rl.items() if m.startswith("smcspo_gym.rl.")}
    assert {"smcspo_gym.rl.config", "smcspo_gym.rl.run_dir", "smcspo_gym.rl.callbacks"} <= set(rl)
    assert _cycle(rl) is None
    # rl.evaluate takes what it needs explicitly: it does not read a TrainConfig
    assert "smcspo_gym.rl.train" not in graph["smcspo_gym.rl.evaluate"]
    assert "smcspo_gym.rl.callbacks" not in graph["smcspo_gym.rl.evaluate"]


def test_lower_layers_do_not_import_higher_ones() -> None:
    wrong = sorted(
        (module, target)
        for module, targets in import_graph().items()
        if _in(module, LOWER)
        for target in targets
        if _in(target, HIGHER)
    )
    assert wrong == []


def test_episodes_imports_no_other_layer_above_the_envs() -> None:
    allowed = ("smcspo_gym.io", "smcspo_gym.envs", "smcspo_gym.sim")
    targets = import_graph()["smcspo_gym.episodes"]
    assert all(_in(t, allowed) for t in targets), targets


def test_each_rl_module_imports_only_those_before_it_in_the_documented_order() -> None:
    order = [
        "run_dir",
        "budget",
        "episode_sources",
        "bases",
        "algos",
        "shaping",
        "wrapping",
        "model_files",
        "policies",
        "config",
        "plots",
        "evaluate",
        "checkpoints",
        "envs",
        "plan",
        "callbacks",
    ]
    order = [f"smcspo_gym.rl.{m}" for m in [*order, "train"]]
    graph = import_graph()
    for i, module in enumerate(order):
        later = {t for t in graph[module] if t.startswith("smcspo_gym.rl.")} - set(order[:i])
        assert later == set(), (module, later)


def _rank(module: str) -> int:
    """The index in :data:`LAYERS` of the module's layer (the longest matching prefix)."""
    best = None
    for i, layer in enumerate(LAYERS):
        for prefix in layer:
            if module == prefix or (module.startswith(prefix + ".") and prefix != "smcspo_gym"):
                if best is None or len(prefix) > best[1]:
                    best = (i, len(prefix))
    assert best is not None, f"{module} is in no layer of LAYERS (docs/architecture.md)"
    return best[0]


def test_every_module_is_in_a_documented_layer() -> None:
    graph = import_graph()
    assert _rank("smcspo_gym") == _rank("smcspo_gym.envs.tracking") == 3
    assert _rank("smcspo_gym.rl.policies") > _rank("smcspo_gym.evaluation.run")
    for module in graph:
        _rank(module)


def test_no_module_imports_a_higher_layer() -> None:
    """The whole graph, by layer: evaluation does not reach up into rl for the trained
    policies (the RL layer hands its loaders down to smcspo_gym.agent_names instead)."""
    graph = import_graph()
    upward = sorted(
        (module, target)
        for module, targets in graph.items()
        for target in targets
        if _rank(target) > _rank(module)
    )
    assert upward == []
    assert "smcspo_gym.rl.policies" not in graph["smcspo_gym.evaluation.run"]


#: Where no module may take a private name of another: the two packages and the scripts.
#: Tests may (a test of a module's own helper reads it where it lives).
PRIVATE_NAME_ROOTS = (*ROOTS, ROOT.parent / "scripts")


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _module_bindings(tree: ast.AST, modules: dict[str, Path]) -> dict[str, str]:
    """``local name -> project module`` for every import that binds a module of the project."""
    bound: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] in TOPS:
                    name = alias.name if alias.asname else alias.name.split(".")[0]
                    bound[alias.asname or name] = name
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            for alias in node.names:
                if f"{node.module}.{alias.name}" in modules:
                    bound[alias.asname or alias.name] = f"{node.module}.{alias.name}"
    return bound


def private_imports(path: Path, modules: dict[str, Path]) -> list[tuple[int, str, str]]:
    """``(line, module, name)`` for every private ``name`` that ``path`` takes from another
    project ``module``: ``from module import _name``, or ``module._name`` on an imported module.

    A private *module* (``_substeps``, ``_deprecated``, ``cli._common``) is the business of its
    own package: importing it from inside that package is no crossing.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _script_or_module(path)
    found: list[tuple[int, str, str]] = []

    def crossing(module: str, name: str) -> bool:
        full = f"{module}.{name}"
        if full in modules:  # a submodule: allowed from inside its package
            return not (here == module or here.startswith(module + "."))
        return module != here

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and not node.level and node.module:
            if node.module.split(".")[0] not in TOPS:
                continue
            for alias in node.names:
                if _private(alias.name) and crossing(node.module, alias.name):
                    found.append((node.lineno, node.module, alias.name))
    bound = _module_bindings(tree, modules)
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _private(node.attr)):
            continue
        chain, value = [], node.value
        while isinstance(value, ast.Attribute):
            chain.append(value.attr)
            value = value.value
        if isinstance(value, ast.Name) and value.id in bound:
            module = ".".join([bound[value.id], *reversed(chain)])
            if module in modules and crossing(module, node.attr):
                found.append((node.lineno, module, node.attr))
    return found


def _script_or_module(path: Path) -> str:
    """The dotted name of a package module, or ``scripts.<name>`` for a script."""
    for root in ROOTS:
        if root in path.parents:
            parts = path.relative_to(root.parent).with_suffix("").parts
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    return f"scripts.{path.stem}"


def test_the_private_name_check_sees_both_forms_and_spares_private_modules(tmp_path) -> None:
    modules = _modules()
    script = tmp_path / "scripts" / "probe.py"
    script.parent.mkdir()
    script.write_text(
        "import smcspo_gym.rl.train as training\n"
        "from smcspo_gym.evaluation import report\n"
        "from smcspo_gym.io import _x, write_json\n"
        "training._vec_env(1)\n"
        "report._clean(2)\n"
        "report.__doc__\n",
        encoding="utf-8",
    )
    assert sorted(private_imports(script, modules)) == [
        (3, "smcspo_gym.io", "_x"),
        (4, "smcspo_gym.rl.train", "_vec_env"),
        (5, "smcspo_gym.evaluation.report", "_clean"),
    ]
    # the package imports its own private module: no crossing
    assert private_imports(ROOT / "__init__.py", modules) == []


def test_no_module_takes_a_private_name_of_another() -> None:
    """smcspo_gym/, agents/ and scripts/ share only public names: a helper that another module
    needs is public (or lives where it is used)."""
    modules = _modules()
    wrong = [
        f"{_script_or_module(path)} (line {line}) imports {name} from {module}"
        for root in PRIVATE_NAME_ROOTS
        for path in sorted(root.rglob("*.py"))
        for line, module, name in private_imports(path, modules)
    ]
    assert wrong == [], "private names used across modules:\n" + "\n".join(wrong)
