"""Shared fixtures: the shipped robots, their generated packages, golden-file update flag."""

from __future__ import annotations

from pathlib import Path

import pytest

from mrpgen.description import load
from mrpgen.package import load_package

ROOT = Path(__file__).resolve().parent.parent
ROBOT_FILES = sorted((ROOT / "robots").glob("*.yaml"))


def pytest_addoption(parser):
    parser.addoption("--update", action="store_true",
                     help="rewrite generated/ from robots/ instead of comparing")


@pytest.fixture(scope="session")
def update(request) -> bool:
    return request.config.getoption("--update")


def generated_folder(robot_file: Path) -> Path:
    return ROOT / "generated" / load(robot_file).name


@pytest.fixture(scope="session", params=[p.name for p in ROBOT_FILES])
def shipped(request):
    """(robot description, generated package) of every robots/*.yaml."""
    path = ROOT / "robots" / request.param
    robot = load(path)
    return robot, load_package(ROOT / "generated" / robot.name)
