"""Shared fixtures. The end-to-end fixtures build the real workflow once on a tiny twin."""

from __future__ import annotations

import pytest

from visrssi.contract.site import load_site
from visrssi.testing.minew import FIXTURE as MINEW
from visrssi.testing.project import WorkflowRun, project_copy, run


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> WorkflowRun:
    """`snakemake --cores 2 all` on the tiny twin, run once for the whole test session."""
    root = project_copy(tmp_path_factory.mktemp("tiny"))
    result = run(["snakemake", "--cores", "2", "all"], root)
    return WorkflowRun(root=root, result=result)


@pytest.fixture(scope="module")
def site():
    """The recorded Minew session's site (tests/fixtures/minew), for the parse tests."""
    return load_site(MINEW / "site.json")
