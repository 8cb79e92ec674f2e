"""The import drawing of smcspo_gym: no circle, and the lower layers never import the higher ones.

Every ``import`` of a ``smcspo_gym`` module in the package's source is an edge, also one inside a
function (a lazy import is still a dependency). The deprecated aliases at the top of the package
(``smcspo_gym/training.py``, ...) point at their new modules through ``importlib`` and are not
edges.
"""

from __future__ import annotations

import ast
from pathlib import Path

import smcspo_gym

ROOT = Path(smcspo_gym.__file__).parent
#: Layers that must not import the higher ones.
LOWER = ("smcspo_gym.sim", "smcspo_gym.envs", "smcspo_gym.episodes", "smcspo_gym.io")
HIGHER = ("smcspo_gym.evaluation", "smcspo_gym.rl", "smcspo_gym.cli", "smcspo_gym.bench")


def _modules() -> dict[str, Path]:
    """The package's modules: its ``.py`` files and its compiled extensions (``_substeps``)."""
    found = {}
    for path in [*ROOT.rglob("*.so"), *ROOT.rglob("*.c")]:  # built or not
        found[".".join((*path.relative_to(ROOT.parent).parent.parts, path.name.split(".")[0]))] = (
            path
        )
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _target(name: str, modules: dict[str, Path]) -> str | None:
    """The module an imported dotted name refers to (a module, or the package holding it)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph() -> dict[str, set[str]]:
    """``module -> the smcspo_gym modules it imports``."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        if path.suffix != ".py":
            continue
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                names = [f"{base}.{a.name}" for a in node.names]
            for name in names:
                if name.split(".")[0] != "smcspo_gym":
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
    # a lazy import inside a function: evaluation.run loads trained policies from rl.policies
    assert "smcspo_gym.rl.policies" in graph["smcspo_gym.evaluation.run"]


def test_the_cycle_finder_finds_a_circle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_the_package_has_no_import_circle() -> None:
    assert _cycle(import_graph()) is None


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
        "bases",
        "policies",
        "config",
        "plots",
        "evaluate",
        "checkpoints",
        "callbacks",
    ]
    order = [f"smcspo_gym.rl.{m}" for m in [*order, "train"]]
    graph = import_graph()
    for i, module in enumerate(order):
        later = {t for t in graph[module] if t.startswith("smcspo_gym.rl.")} - set(order[:i])
        assert later == set(), (module, later)
