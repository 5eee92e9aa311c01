"""Suite-wide hooks.

With ``IARC_GYM_REQUIRE_ALL=1`` in the environment (CI sets it, with every extra
installed) a skipped test or a skipped module is reported as a failure, so that a missing
dependency cannot pass CI by skipping its tests. Only tests marked ``sitl`` (they need a
real autopilot SITL, opt in through ``IARC_GYM_SITL_URL``) may still skip, and tests
marked ``rllib`` where RLlib cannot be installed: it pins gymnasium 1.2.2, so with a newer
gymnasium they skip (CI runs the suite a second time on gymnasium 1.2.2 with
``iarc-gym[rllib]``, where they must run).

Without it (the README's test command on a bare machine, the ``test`` extra alone) a
skip must name the extra that would run the test (``tests/extras.py``): importorskip's
"could not import 'M'" is completed with the extra of M, and a skip that names none fails.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from extras import with_extra

REQUIRE_ALL = "IARC_GYM_REQUIRE_ALL"
MAY_SKIP = "sitl"
BROWSER = "browser"
"""Tests that need a headless Chromium, which no extra installs: they may skip."""


def require_all() -> bool:
    return os.environ.get(REQUIRE_ALL, "").strip() not in ("", "0")


RLLIB_GYMNASIUM = "1.2.2"
"""The gymnasium release RLlib pins."""


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "sitl: needs a real autopilot SITL at the address in IARC_GYM_SITL_URL"
    )
    config.addinivalue_line(
        "markers", f"rllib: needs ray[rllib], which pins gymnasium {RLLIB_GYMNASIUM}"
    )
    config.addinivalue_line("markers", f"{BROWSER}: needs a headless Chromium on the PATH")


def may_skip(item) -> bool:
    """Whether a skip of ``item`` is allowed with IARC_GYM_REQUIRE_ALL: a ``sitl`` test,
    or an ``rllib`` test under a gymnasium other than the one RLlib pins."""
    if item.get_closest_marker(MAY_SKIP) is not None:
        return True
    if item.get_closest_marker(BROWSER) is not None:
        return True
    if item.get_closest_marker("rllib") is not None:
        return _newer_gymnasium()
    return False


def pytest_report_header(config):
    if require_all():
        return f"{REQUIRE_ALL}=1: a skip fails, except in tests marked {MAY_SKIP}"
    return None


def _skip_reason(report) -> str:
    if isinstance(report.longrepr, tuple) and len(report.longrepr) == 3:
        return str(report.longrepr[2])
    return str(report.longrepr)


def _name_the_extra(report, item, what: str) -> None:
    """Complete the reason of a skip with the extra that would run the test, or turn a
    skip that names none (and is no SITL test's) into a failure."""
    reason = _skip_reason(report)
    named = with_extra(reason)
    if named is None:
        if item is not None and (
            item.get_closest_marker(MAY_SKIP) is not None
            or item.get_closest_marker(BROWSER) is not None
        ):
            return
        report.outcome = "failed"
        report.longrepr = f"{what} was skipped without naming the extra that would run it: {reason}"
    elif isinstance(report.longrepr, tuple) and len(report.longrepr) == 3:
        path, line, _ = report.longrepr
        if item is not None and Path(path).name == "extras.py":  # where the test skipped
            path, line = item.location[0], item.location[1] + 1
        report.longrepr = (path, line, named)


def _fail_skip(report, what: str) -> None:
    report.outcome = "failed"
    report.longrepr = (
        f"{what} was skipped, but {REQUIRE_ALL} is set (only tests marked {MAY_SKIP!r} "
        f"may skip): {_skip_reason(report)}"
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and not hasattr(report, "wasxfail"):
        _name_the_extra(report, item, "the test")
        if report.skipped and require_all() and not may_skip(item):
            _fail_skip(report, "the test")


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    what = f"collecting {collector.nodeid or collector.name}"
    if report.skipped:
        _name_the_extra(report, None, what)
    if report.skipped and require_all():
        _fail_skip(report, what)


def _newer_gymnasium() -> bool:
    import gymnasium

    return gymnasium.__version__ != RLLIB_GYMNASIUM


def pytest_sessionfinish(session, exitstatus):
    """The backstop: a skip that no hook above could turn into a failure (a conftest
    that skips its whole directory) still fails the run."""
    if not require_all():
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is None:
        return
    left = [
        r
        for r in reporter.stats.get("skipped", [])
        if not hasattr(r, "wasxfail")
        and MAY_SKIP not in getattr(r, "keywords", {})
        and not ("rllib" in getattr(r, "keywords", {}) and _newer_gymnasium())
    ]
    if left:
        reporter.write("\n")
        reporter.write_sep(
            "=",
            f"{REQUIRE_ALL} is set and {len(left)} skip(s) are not of tests marked "
            f"{MAY_SKIP!r}: failing the run",
            red=True,
        )
        for r in left:
            reporter.write_line(f"  {r.nodeid or '?'}: {_skip_reason(r)}")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture(scope="session")
def ray_session():
    """One local Ray of 2 CPUs for the whole test session, started as the ray backend
    starts one (no usage statistics, no dashboard); skips without Ray
    (``pip install 'iarc-gym[ray]'``)."""
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    pytest.importorskip("ray")
    from iarc_gym.evaluation.backends import connect_ray, disconnect_ray

    ray, started = connect_ray(2, None)
    yield ray
    if started:
        disconnect_ray(ray)
