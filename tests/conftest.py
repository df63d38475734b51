"""Fixtures and hooks of the whole suite; the plain helpers are in tests/helpers.py."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def default_scene():
    from rastercli import load_scene

    return load_scene()


_SUMMARY_LINES: list[str] = []


@pytest.fixture(scope="session")
def summary_lines() -> list[str]:
    """Lines a test module leaves for the end of the run (the fuzz tests' count of valid cases):
    append to this list."""
    return _SUMMARY_LINES


def pytest_terminal_summary(terminalreporter) -> None:
    for line in _SUMMARY_LINES:
        terminalreporter.write_line(line)


@pytest.fixture
def run(tmp_path, monkeypatch):
    """The command line in a folder of the test's own: run("render", "-o", "x.png")."""
    from click.testing import CliRunner

    from rastercli.cli import main

    monkeypatch.chdir(tmp_path)

    def invoke(*args):
        return CliRunner().invoke(main, [str(a) for a in args])

    return invoke
