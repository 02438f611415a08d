"""pytest plugin of `./tasks test` (scripts/run-tests.sh): one line per test file when it is done (its
counts and time, the overall count, the time so far and an estimate of the time left) instead of a
dot per test. pytest's own summary, failures and the -ra list still follow at the end.

    PYTHONPATH=scripts python -m pytest -p pytest_per_file tests
"""

from __future__ import annotations

import collections
import time

import pytest


class PerFile:
    def __init__(self, config):
        self.config = config
        self.total = 0
        self.done = 0
        self.t0 = time.monotonic()
        self.file_t0 = None
        self.run_t0 = None
        self.counts = collections.Counter()

    def write(self, line: str):
        tr = self.config.pluginmanager.get_plugin("terminalreporter")
        if tr is not None:
            tr.write_line(line)

    @pytest.hookimpl(trylast=True)
    def pytest_collection_finish(self, session):
        self.total = len(session.items)
        files = len({item.nodeid.split("::")[0] for item in session.items})
        self.write(f"running {self.total} tests in {files} files: one line per file when it is done")

    @pytest.hookimpl(tryfirst=True)
    def pytest_report_teststatus(self, report, config):
        """The category of each report as pytest's own, without its letter (the dot)."""
        if hasattr(report, "wasxfail"):
            return None
        if report.passed:
            return ("passed", "", "") if report.when == "call" else ("", "", "")
        if report.skipped:
            return "skipped", "", ""
        if report.failed:
            return ("failed", "", "") if report.when == "call" else ("error", "", "")
        return None

    def pytest_runtest_logreport(self, report):
        if report.when == "call" or (report.when == "setup" and not report.passed):
            kind = "xfailed" if hasattr(report, "wasxfail") else report.outcome
            if report.failed and report.when != "call":
                kind = "error"
            self.counts[kind] += 1

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item, nextitem):
        if self.file_t0 is None:
            self.file_t0 = self.run_t0 = time.monotonic()
        yield
        self.done += 1
        if nextitem is None or nextitem.path != item.path:
            self.file_done(item.nodeid.split("::")[0])

    def file_done(self, name: str):
        now = time.monotonic()
        counts = ", ".join(f"{n} {k}" for k, n in sorted(self.counts.items())) or "no tests run"
        elapsed = now - self.t0
        left = ""
        if 0 < self.done < self.total:  # from the tests' time so far (not the collection's)
            left = f", about {_mmss((now - self.run_t0) / self.done * (self.total - self.done))} left"
        self.write(f"{name}: {counts} in {now - self.file_t0:.1f} s   "
                   f"[{self.done}/{self.total} tests, {_mmss(elapsed)} elapsed{left}]")
        self.counts.clear()
        self.file_t0 = now


def _mmss(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def pytest_configure(config):
    config.pluginmanager.register(PerFile(config), "per-file-lines")
