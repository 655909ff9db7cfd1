"""Shared fixtures. The end-to-end fixtures build the real workflow once per test run on a tiny twin.

The suite runs on two xdist workers (pyproject.toml), module by module. The shared builds are made
once for both (`shared_build`), and the modules are ordered so that the two builds start at once,
each on its own worker, while the modules that need neither fill the time until they are done.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from visrssi.contract.site import load_site
from visrssi.testing.minew import FIXTURE as MINEW
from visrssi.testing.project import RADIO_CONFIG, TINY_CONFIG, WorkflowRun, shared_build

SHARED_BUILDS = ("tiny_run", "radio_run")


@pytest.fixture(scope="session")
def shared_dir(tmp_path_factory, worker_id) -> Path:
    """A folder that every worker of this test run sees (each worker's own base folder lies in it)."""
    base = tmp_path_factory.getbasetemp()
    return base if worker_id == "master" else base.parent


@pytest.fixture(scope="session")
def tiny_run(shared_dir) -> WorkflowRun:
    """`snakemake --cores 2 all` on the tiny twin (tests/configs/tiny.yaml)."""
    return shared_build(shared_dir, "tiny", TINY_CONFIG)


@pytest.fixture(scope="session")
def radio_run(shared_dir) -> WorkflowRun:
    """`snakemake --cores 2 all` on the radio-only tiny twin (tests/configs/radio.yaml): for the tests
    of which jobs run and what DVC records, where SfM is not the subject."""
    return shared_build(shared_dir, "radio", RADIO_CONFIG)


def pytest_collection_modifyitems(items):
    """Modules in the order the workers take them: the first that reads each shared build, then those
    that read none, then the rest (the order within a module is kept)."""
    builds = {}
    for item in items:
        needs = builds.setdefault(item.module.__name__, set())
        needs.update(name for name in SHARED_BUILDS if name in item.fixturenames)
    openers = [next((m for m, needs in builds.items() if name in needs), None) for name in SHARED_BUILDS]

    def rank(module: str) -> int:
        if module in openers:
            return openers.index(module)
        return len(SHARED_BUILDS) + bool(builds[module])

    order = {module: (rank(module), i) for i, module in enumerate(builds)}
    items.sort(key=lambda item: order[item.module.__name__])


@pytest.fixture(scope="module")
def site():
    """The recorded Minew session's site (tests/fixtures/minew), for the parse tests."""
    return load_site(MINEW / "site.json")
