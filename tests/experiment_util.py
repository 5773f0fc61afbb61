"""What the tests of the quick experiments share: a run context on the data set whose quick models
come from the run's model cache (trained once per test run, by the first worker that needs them:
the ``quick_model_cache`` fixture), each experiment run once per context, and its figures."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from pcaif_apps.experiments import Context, run_experiment

_DONE: dict[tuple[Path, str], dict[str, Any]] = {}


def quick_context(tmp_path_factory: pytest.TempPathFactory, data_path: Path, model_cache: Path) -> Context:
    return Context(out=tmp_path_factory.mktemp("experiments"), quick=True, data=str(data_path), log=lambda s: None,
                   model_cache=str(model_cache))


def result(ctx: Context, name: str) -> dict[str, Any]:
    """Run the experiment once per context; return its JSON as written."""
    key = (ctx.out, name)
    if key not in _DONE:
        run_experiment(name, ctx)
        _DONE[key] = json.loads((ctx.out / f"{name}.json").read_text())
    return _DONE[key]


def figures_exist(ctx: Context, res: dict[str, Any]) -> None:
    assert res["figures"], "no figure written"
    for f in res["figures"]:
        assert (ctx.out / f).stat().st_size > 1000, f
