"""The documentation cannot drift from the code.

- Every Python block of README.md and of every docs/*.md page runs on its own (a fresh
  namespace: a reader may paste any one block), unless it is marked illustrative
  (``<!-- illustrative: why -->``) or run by another test (``<!-- run by tests/...: how -->``) on
  the line before it.
- Every command shown in a bash block of those two pages runs with short settings, or the block
  is marked illustrative on the page (``<!-- illustrative: why -->`` on the line before it).
- The README stays a front page (at most 150 lines) and its test command is what `.ci/run` runs.
- Every repository path that README.md and docs/*.md cite (in backticks, in links, in commands)
  exists, and every ``smcspo_gym.x`` / ``agents.x`` name they cite imports.
- The site's generators (scripts/docs_hooks.py) list every public module and every env option,
  and the site builds with ``mkdocs build --strict`` with no asset from another host.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
GETTING_STARTED = ROOT / "docs" / "getting-started.md"
RUN_PAGES = (README, GETTING_STARTED)
DOC_PAGES = (README, *sorted((ROOT / "docs").glob("*.md")))
ILLUSTRATIVE = "<!-- illustrative:"
#: A block run by another test (named in the marker), not by this file.
RUN_ELSEWHERE = "<!-- run by "

sys.path.insert(0, str(ROOT / "scripts"))
import docs_hooks  # noqa: E402

# --------------------------------------------------------------------------- code blocks


def fenced_blocks(text: str) -> list[tuple[str, str, bool]]:
    """``(language, code, not run here)`` of each fenced block, in order.

    The flag is set for a block marked illustrative or run by another test.
    """
    blocks = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        match = re.match(r"^(\s*)```(\w*)\s*$", line)
        if not match:
            i += 1
            continue
        indent, lang = match.groups()
        j = i - 1
        while j >= 0 and not lines[j].strip():
            j -= 1
        illustrative = j >= 0 and lines[j].strip().startswith((ILLUSTRATIVE, RUN_ELSEWHERE))
        body = []
        i += 1
        while i < len(lines) and not re.match(rf"^{re.escape(indent)}```\s*$", lines[i]):
            body.append(lines[i][len(indent) :])
            i += 1
        blocks.append((lang, "\n".join(body) + "\n", illustrative))
        i += 1
    return blocks


def python_blocks() -> list[tuple[Path, int, str]]:
    """``(page, number on the page, code)`` of every Python block this file runs."""
    found = []
    for page in DOC_PAGES:
        blocks = [c for lang, c, elsewhere in fenced_blocks(page.read_text()) if lang == "python"]
        runs = [
            c
            for lang, c, elsewhere in fenced_blocks(page.read_text())
            if lang == "python" and not elsewhere
        ]
        found += [(page, blocks.index(code) + 1, code) for code in runs]
    return found


def test_the_pages_with_code_have_python_blocks_that_run_here() -> None:
    pages = {page.name for page, _, _ in python_blocks()}
    assert {"README.md", "getting-started.md", "agents.md", "panda.md", "arms.md"} <= pages


@pytest.mark.parametrize(
    ("page", "number", "code"),
    python_blocks(),
    ids=[f"{page.name}-{n}" for page, n, _ in python_blocks()],
)
def test_every_python_block_runs_on_its_own(
    page: Path, number: int, code: str, tmp_path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "__docs__"}
    try:
        exec(compile(code, f"{page.name}[python block {number}]", "exec"), namespace)
    except Exception as exc:  # pragma: no cover - the failure message
        pytest.fail(f"{page.name}, python block {number} raised {exc!r} run on its own:\n{code}")


# Short settings per program: a shown command runs with these appended (a later option wins).
SHORT = {
    "smcspo-eval": ["--set", "episode_seconds=1.5", "--window-start", "0.5", "--quiet"],
}


def shown_commands(page: Path) -> list[str]:
    """The commands of the page's bash blocks that are not marked illustrative."""
    commands = []
    for lang, code, illustrative in fenced_blocks(page.read_text()):
        if lang not in ("bash", "sh", "console") or illustrative:
            continue
        for line in code.replace("\\\n", " ").splitlines():
            line = line.split("  #", 1)[0].strip()
            if line:
                commands.append(line)
    return commands


@pytest.mark.parametrize("page", RUN_PAGES, ids=lambda p: p.name)
def test_every_shown_command_is_run_here_or_marked_illustrative(page: Path) -> None:
    for command in shown_commands(page):
        program = shlex.split(command)[0]
        assert program in SHORT, (
            f"{page.name}: `{command}` is neither run by this test (add its short settings to "
            "SHORT) nor marked illustrative on the page"
        )


@pytest.mark.slow  # a short smcspo-eval run: a few seconds on a quiet machine
def test_the_first_smcspo_eval_of_getting_started_writes_the_files_it_lists(tmp_path) -> None:
    commands = shown_commands(GETTING_STARTED)
    assert commands, "Getting started shows no command that the tests run"
    for command in commands:
        argv = shlex.split(command)
        done = subprocess.run(
            argv + SHORT[argv[0]], cwd=tmp_path, capture_output=True, text=True, timeout=600
        )
        assert done.returncode == 0, done.stderr
        assert "| agent |" in done.stdout  # the comparison table
    # The table of output files: each file not marked as the default run's only is written.
    out = tmp_path / "results" / "first"
    text = GETTING_STARTED.read_text()
    table = text[text.index("| file | what it is |") :].split("\n\n", 1)[0]
    rows = [r for r in table.splitlines() if r.startswith("| `")]
    listed = 0
    for row in rows:
        if "default run" in row:
            continue
        for name in re.findall(r"`([\w.]+\.(?:json|csv|png))`", row.split("|")[1]):
            assert (out / name).exists(), f"Getting started lists {name}, which was not written"
            listed += 1
    assert listed >= 4
    results = json.loads((out / "results.json").read_text())
    assert set(results["envs"]) == {"SCARA-v0"}


# --------------------------------------------------------------------------- the README


def test_readme_is_a_front_page_of_at_most_150_lines() -> None:
    assert len(README.read_text().splitlines()) <= 150


def _ci_commands() -> list[str]:
    lines = (
        line.split("#", 1)[0].strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
    )
    return [line for line in lines if line]


def test_readme_test_command_is_what_ci_runs() -> None:
    blocks = [code for lang, code, _ in fenced_blocks(README.read_text()) if lang == "bash"]
    test_command = next(code.strip() for code in blocks if "pytest" in code)
    parts = [p.strip() for p in test_command.split("&&")]
    assert parts[0] == "pip install torch==2.13.0"
    extras = set(re.fullmatch(r'pip install "\.\[([\w,]+)\]"', parts[1]).group(1).split(","))
    assert parts[2] == "pytest"
    ci = _ci_commands()
    assert "python -m pip install --quiet torch==2.13.0" in ci
    installs = [c for c in ci if re.search(r'"\.\[[\w,]+\]"', c)]
    ci_extras = set(re.search(r'"\.\[([\w,]+)\]"', installs[0]).group(1).split(","))
    assert extras <= ci_extras, (extras, ci_extras)
    assert any(c.split()[0] == "pytest" for c in ci)
    # and CI builds the site after the tests
    pytest_at = next(i for i, c in enumerate(ci) if c.split()[0] == "pytest")
    assert any("mkdocs build --strict" in c for c in ci[pytest_at:])


# --------------------------------------------------------------------------- cited paths

TOP = {p.name for p in ROOT.iterdir()} - {".git", ".venv", ".ci-venv", "site"}
_PATH = re.compile(r"^\.?[\w][\w.\-]*(?:/[\w.\-]+)*/?$")
_NAME = re.compile(r"^(?:smcspo_gym|agents)(?:\.\w+)+$")


def _strip_code(text: str) -> str:
    return re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)


def cited_paths(page: Path) -> list[str]:
    """Repository paths a page cites: backticked, linked, or in a shown command."""
    text = page.read_text()
    candidates = re.findall(r"`([^`\s]+)`", _strip_code(text))
    for lang, code, _ in fenced_blocks(text):
        if lang in ("bash", "sh", "console"):
            candidates += code.split()
    found = []
    for c in candidates:
        c = c.rstrip(".,;:)")
        if _PATH.match(c) and "/" in c and c.split("/", 1)[0] in TOP:
            found.append(c)
        elif c in TOP and "." in c:
            found.append(c)
    return found


def cited_links(page: Path) -> list[str]:
    """Relative link targets of a page (no URL, no pure anchor, no generated API page)."""
    targets = re.findall(r"\]\(([^)\s]+)\)", _strip_code(page.read_text()))
    return [
        t.split("#", 1)[0]
        for t in targets
        if not re.match(r"^[a-z]+:", t) and not t.startswith("#") and not t.startswith("api/")
    ]


@pytest.mark.parametrize("page", DOC_PAGES, ids=lambda p: p.name)
def test_every_repository_path_the_page_cites_exists(page: Path) -> None:
    missing = [p for p in cited_paths(page) if not (ROOT / p).exists()]
    missing += [
        t for t in cited_links(page) if not (page.parent / t).exists() and not (ROOT / t).exists()
    ]
    assert not missing, f"{page.relative_to(ROOT)} cites paths that do not exist: {missing}"


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        module = ".".join(parts[:k])
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                obj = importlib.import_module(module)
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


@pytest.mark.parametrize("page", DOC_PAGES, ids=lambda p: p.name)
def test_every_module_and_name_the_page_cites_imports(page: Path) -> None:
    names = {
        m.group(1).rstrip(".")
        for m in re.finditer(
            r"`((?:smcspo_gym|agents)(?:\.\w+)+)[`(]", _strip_code(page.read_text())
        )
    }
    missing = sorted(n for n in names if _NAME.match(n) and not _resolves(n))
    assert not missing, f"{page.relative_to(ROOT)} cites names that do not import: {missing}"


def test_the_path_check_catches_what_the_old_readme_cited(tmp_path) -> None:
    old = tmp_path / "README.md"
    old.write_text(
        "The substeps run in C (`smcspo_gym/_substeps.c`); see `tests/test_observer_protocol.py`"
        " and [the map](docs/architecture.md).\n"
    )
    assert cited_paths(old) == [
        "smcspo_gym/_substeps.c",
        "tests/test_observer_protocol.py",
    ]
    assert [p for p in cited_paths(old) if not (ROOT / p).exists()] == cited_paths(old)


# --------------------------------------------------------------------------- the generators


def _tree(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_public_modules_skip_private_and_deprecated_alias_modules(tmp_path) -> None:
    _tree(
        tmp_path,
        {
            "smcspo_gym/__init__.py": '"""Top."""\n',
            "smcspo_gym/io.py": '"""Writer."""\n',
            "smcspo_gym/_private.py": '"""Private."""\n',
            "smcspo_gym/env.py": (
                '"""Deprecated: the old path."""\n\nfrom smcspo_gym._deprecated import alias\n'
            ),
            "smcspo_gym/old.py": '"""Old."""\nfrom smcspo_gym._deprecated import alias\n',
            "smcspo_gym/bench/__init__.py": '"""Bench."""\n',
            "smcspo_gym/bench/rows.py": '"""Rows."""\n',
            "smcspo_gym/_hidden/mod.py": '"""Hidden."""\n',
            "smcspo_gym/data/notes.py": '"""Not a package."""\n',
            "agents/__init__.py": '"""Agents."""\n',
        },
    )
    modules = [m for m, _ in docs_hooks.public_modules(str(tmp_path))]
    assert modules == [
        "agents",
        "smcspo_gym",
        "smcspo_gym.bench",
        "smcspo_gym.bench.rows",
        "smcspo_gym.io",
    ]
    pages = [docs_hooks.page_uri(m, p) for m, p in docs_hooks.public_modules(str(tmp_path))]
    assert pages[:3] == [
        "api/agents/index.md",
        "api/smcspo_gym/index.md",
        "api/smcspo_gym/bench/index.md",
    ]
    nav = docs_hooks.nav_section(docs_hooks.public_modules(str(tmp_path)))
    assert nav[0] == {"Overview": "api/index.md"}
    assert {
        "smcspo_gym": [
            {"smcspo_gym": "api/smcspo_gym/index.md"},
            {
                "smcspo_gym.bench": [
                    {"smcspo_gym.bench": "api/smcspo_gym/bench/index.md"},
                    {"rows": "api/smcspo_gym/bench/rows.md"},
                ]
            },
            {"io": "api/smcspo_gym/io.md"},
        ]
    } in nav


def test_the_real_package_tree_has_a_page_for_every_public_module() -> None:
    modules = dict(docs_hooks.public_modules())
    for name in (
        "smcspo_gym.envs.tracking",
        "smcspo_gym.envs.options",
        "smcspo_gym.episodes",
        "smcspo_gym.sweep",
        "smcspo_gym.rl.train",
        "agents.controllers",
        "agents.observers",
    ):
        assert name in modules
    for name, path in modules.items():
        assert not any(part.startswith("_") for part in name.split("."))
        assert not docs_hooks.is_deprecated_alias(path)
        with warnings.catch_warnings():
            warnings.simplefilter("error", DeprecationWarning)  # no deprecated alias listed
            try:
                importlib.import_module(name)
            except ModuleNotFoundError as exc:  # an optional extra (e.g. [rl]) not installed
                if (exc.name or "").split(".")[0] in ("smcspo_gym", "agents"):
                    raise


def test_api_pages_document_each_name_at_its_home_only() -> None:
    page = docs_hooks.page_markdown("agents", str(ROOT / "agents" / "__init__.py"))
    assert "members: false" in page  # agents re-exports; SMCSPO is documented in controllers
    page = docs_hooks.page_markdown("agents.controllers", str(ROOT / "agents" / "controllers.py"))
    assert "- SMCSPO" in page and "- SMC\n" in page and "- CTM" in page


def test_the_options_table_has_every_option_of_OPTIONS_once() -> None:
    from smcspo_gym.envs.options import OPTIONS

    table = docs_hooks.options_table()
    rows = [r for r in table.splitlines() if r.startswith("| `")]
    assert [re.match(r"\| `(\w+)`", r).group(1) for r in rows] == list(OPTIONS)
    page = (ROOT / "docs" / "environments.md").read_text()
    assert page.count("<!-- generated: options -->") == 1
    expanded = docs_hooks.expand_markers(page)
    for name, option in OPTIONS.items():
        assert f"| `{name}` |" in expanded and option.doc.replace("|", "\\|") in expanded


def test_the_envs_table_reads_every_registered_env() -> None:
    import smcspo_gym

    table = docs_hooks.envs_table()
    for env_id in smcspo_gym.ENV_IDS:
        assert f"`{env_id}`" in table.splitlines()[0]
    assert "| control / physics rate (Hz) | 1000 / 10000 | 600 / 6000 |" in table


def test_an_unknown_marker_is_an_error() -> None:
    with pytest.raises(ValueError, match="unknown generated table 'nope'"):
        docs_hooks.expand_markers("<!-- generated: nope -->\n")


# --------------------------------------------------------------------------- the site

_ASSET = re.compile(
    r"<(?:script|img|iframe|source|link)\b[^>]*\b(?:src|href)=[\"'](?:https?:)?//[^\"']+", re.I
)
_CSS_URL = re.compile(r"(?:url\(\s*[\"']?|@import\s+[\"'])(?:https?:)?//", re.I)


@pytest.mark.slow
def test_the_site_builds_strict_and_offline(tmp_path) -> None:
    if importlib.util.find_spec("mkdocs") is None:
        pytest.skip("needs the [docs] extra")
    site = tmp_path / "site"
    # The mkdocs script, not `python -m mkdocs`: that would put the source tree first on
    # sys.path, and the hooks would import its smcspo_gym instead of the installed one.
    mkdocs = shutil.which("mkdocs", path=os.path.dirname(sys.executable)) or "mkdocs"
    done = subprocess.run(
        [mkdocs, "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        env=os.environ | {"NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stderr[-4000:]
    remote = []
    for path in site.rglob("*"):
        if path.suffix in (".html", ".css") and path.is_file():
            text = path.read_text(errors="replace")
            remote += [f"{path.relative_to(site)}: {m}" for m in _ASSET.findall(text)]
            remote += [f"{path.relative_to(site)}: css url" for m in _CSS_URL.findall(text)]
    assert not remote, remote[:10]
    for module, path in docs_hooks.public_modules():
        assert (site / docs_hooks.page_uri(module, path).replace(".md", ".html")).exists(), module
    environments = (site / "environments.html").read_text()
    assert "<!-- generated:" not in environments
    assert "reward_shape" in environments and "mass_scale" in environments


def test_unit_stars_render_as_written_outside_code() -> None:
    text = "a torque in N*m and kg*m^2, not `x*y` nor ``N*m``"
    assert docs_hooks.plain_unit_stars(text) == "a torque in N·m and kg·m^2, not `x*y` nor ``N*m``"
