"""The CI rule of tests/conftest.py: with CI=true a skipped `browser` test fails; `shared_data` and
unmarked tests may skip; deselection is not a skip.  Runs small pytest sessions (pytester) whose
conftest is the project's own, so the hook under test is the real one."""
from __future__ import annotations

from pathlib import Path

import pytest

CONFTEST = (Path(__file__).parent / "conftest.py").read_text(encoding="utf-8")

TESTS = '''
import pytest

@pytest.fixture
def no_browser():
    pytest.skip("chromium not installed")

@pytest.mark.browser
def test_browser_setup_skip(no_browser):
    pass

@pytest.mark.browser
def test_browser_body_skip():
    pytest.skip("playwright missing")

@pytest.mark.browser
def test_browser_runs():
    assert True

@pytest.mark.shared_data
def test_data_skip():
    pytest.skip("../shared/data absent")

def test_plain_skip():
    pytest.skip("not relevant here")
'''


@pytest.fixture
def session(pytester):
    pytester.makeconftest(CONFTEST)
    pytester.makeini("[pytest]\nmarkers =\n    browser: b\n    shared_data: s\n")
    pytester.makepyfile(test_ci_rule=TESTS)
    return pytester


def test_ci_turns_browser_skips_into_failures(session, monkeypatch):
    monkeypatch.setenv("CI", "true")
    res = session.runpytest("-rA")
    # a skip in setup (fixture) is reported as an error, in the body as a failure: both fail the run
    res.assert_outcomes(passed=1, failed=1, errors=1, skipped=2)
    assert res.ret != 0
    out = res.stdout.str()
    assert "chromium not installed" in out and "playwright missing" in out
    assert "browser test skipped in CI" in out


@pytest.mark.parametrize("value", [None, "false", "1"])
def test_outside_ci_browser_tests_may_skip(session, monkeypatch, value):
    if value is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", value)
    session.runpytest().assert_outcomes(passed=1, skipped=4)


def test_deselected_browser_tests_are_not_failures_in_ci(session, monkeypatch):
    monkeypatch.setenv("CI", "true")
    res = session.runpytest("-m", "not browser")
    res.assert_outcomes(skipped=2, deselected=3)
