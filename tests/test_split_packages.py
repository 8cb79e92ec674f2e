"""The modules split into packages (issue 19, item 25) keep every name they had, from one place.

``smcspo_gym/bench.py`` became ``smcspo_gym/bench/`` and ``smcspo_gym/evaluation/observers.py``
became ``smcspo_gym/evaluation/observers/``. The lists are the top-level names the two modules
defined before the split; each is importable from the package, and each is the object its new
submodule defines (one definition, no copies).
"""

from __future__ import annotations

import importlib
import inspect

import pytest

OLD_NAMES = {
    "smcspo_gym.bench": (
        "BenchConfig BenchResult ENV_ROBOTS EXTRAS_OFF Recording Row SCHEMA SWEEP_ENV WORKERS "
        "_env_rows closed_loop cpu_model format_table machine_info predict_timing "
        "process_rate raw_pybullet_rate replay_rate run sweep_cells sweep_rows to_json "
        "update_timing vector_rate"
    ).split(),
    "smcspo_gym.evaluation.observers": (
        "COHERENCE_MIN CONDITIONS CSV_FIELDS IDEAL_COUNT LAWS ObserverSuite REVERSAL_SECONDS "
        "SENSITIVITY Stream TUNING_RULES "
        "active_scores aligned_truth csv_rows drive law_label make_observer "
        "markdown_observer_tables measured_magnitude observer_kwargs passive_scores properties "
        "record reversal_times run_suite score sine_response to_json write_observer_results"
    ).split(),
}
#: Private helpers the package re-exported until issue 25 (item 18: no module takes another's
#: private name): each stays where it is defined, and the one the package itself calls is public.
MOVED_PRIVATE = {
    "smcspo_gym.bench.machine": ["_package_version"],
    "smcspo_gym.bench.raw_loop": ["_reference_start", "substeps_per_control_step"],
    "smcspo_gym.bench.report": ["_format_value"],
    "smcspo_gym.bench.scaling": ["_qualified", "_replay_in_process"],
    "smcspo_gym.bench.sweeps": ["_time_backend"],
    "smcspo_gym.evaluation.observers.active": ["_active_entry"],
    "smcspo_gym.evaluation.observers.output": ["_fmt", "_joined", "_num", "_row"],
    "smcspo_gym.evaluation.observers.recording": ["_Recorder"],
}
SUBMODULES = {
    "smcspo_gym.bench": "config machine raw_loop timing scaling sweeps report".split(),
    "smcspo_gym.evaluation.observers": (
        "conditions recording passive active spectra suite output".split()
    ),
}


@pytest.mark.parametrize("package", sorted(OLD_NAMES))
def test_every_name_of_the_old_module_is_importable_from_the_package(package: str) -> None:
    module = importlib.import_module(package)
    assert hasattr(module, "__path__"), f"{package} is a package now"
    missing = [name for name in OLD_NAMES[package] if not hasattr(module, name)]
    assert missing == []


@pytest.mark.parametrize("package", sorted(OLD_NAMES))
def test_each_function_and_class_is_defined_once_in_a_submodule_named_after_its_job(
    package: str,
) -> None:
    module = importlib.import_module(package)
    homes = {f"{package}.{sub}" for sub in SUBMODULES[package]} | {package}
    for sub in SUBMODULES[package]:
        importlib.import_module(f"{package}.{sub}")
    for name in OLD_NAMES[package]:
        obj = getattr(module, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert obj.__module__ in homes, (name, obj.__module__)
            home = importlib.import_module(obj.__module__)
            assert getattr(home, name) is obj, name


@pytest.mark.parametrize("module", sorted(MOVED_PRIVATE))
def test_the_private_helpers_the_package_no_longer_re_exports_live_in_their_submodule(
    module: str,
) -> None:
    home = importlib.import_module(module)
    assert all(callable(getattr(home, name, None)) for name in MOVED_PRIVATE[module])
