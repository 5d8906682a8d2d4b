"""Every scene runner declares itself: a SceneRunner whose declared ``run`` keywords are those
its ``run`` takes, with hooks that agree with them."""

import inspect

import pytest

from tibpm.scenes import RUNNERS
from tibpm.scenes.runner import RUN_KEYWORDS, SceneRunner


@pytest.mark.parametrize("name", sorted(RUNNERS))
def test_a_runner_declares_the_keywords_its_run_takes(name):
    runner = RUNNERS[name]
    assert isinstance(runner, SceneRunner) and runner.name == name
    params = inspect.signature(runner.run).parameters
    assert list(params)[:3] == ["scene", "out_dir", "progress"]
    assert runner.run_keywords == set(params) & set(RUN_KEYWORDS)
    assert set(params) <= {"scene", "out_dir", "progress"} | set(RUN_KEYWORDS)
    assert set(runner.shared_across) <= {f"run.{k}" for k in runner.run_schema}


def test_a_hook_without_its_run_keyword_is_refused():
    osc = RUNNERS["oscillatory_shear"]
    with pytest.raises(ValueError, match="does not take measured="):
        SceneRunner(osc.name, osc.run_schema, osc.defaults, osc.check, osc.describe_terms,
                    osc.run, run_keywords={"shared"}, measure=osc.measure)
    with pytest.raises(ValueError, match="not among"):
        SceneRunner(osc.name, osc.run_schema, osc.defaults, osc.check, osc.describe_terms,
                    osc.run, run_keywords={"verbose"})
