"""The package modules a rule script runs, found from its imports."""

from pathlib import Path

from visrssi.provenance.code_deps import module_deps
from visrssi.provenance.dag import snakemake_jobs
from visrssi.testing.project import REPO_ROOT


def package(tmp_path: Path) -> Path:
    root = tmp_path / "visrssi"
    for name in ("__init__", "a", "b", "c", "unused", "sub/__init__", "sub/d", "sub/e"):
        (root / f"{name}.py").parent.mkdir(parents=True, exist_ok=True)
        (root / f"{name}.py").write_text("")
    (root / "a.py").write_text("import numpy as np\nfrom visrssi.sub import d  # the step\n")
    (root / "sub/d.py").write_text("def f():\n    from visrssi import (\n        c,\n        b as bee,\n    )\n")
    return root


def test_imports_are_followed_through_the_package_in_every_form(tmp_path):
    root = package(tmp_path)
    script = tmp_path / "script.py"
    script.write_text("import visrssi.a as a, os\nprint(a)\n")
    found = {str(p.relative_to(root)) for p in module_deps(script, root)}
    assert found == {"__init__.py", "a.py", "b.py", "c.py", "sub/__init__.py", "sub/d.py"}


def test_every_rule_script_gets_its_modules_as_the_code_input():
    jobs = [j for j in snakemake_jobs(REPO_ROOT) if j.script]
    assert jobs
    for job in jobs:
        modules = module_deps(REPO_ROOT / job.script, REPO_ROOT / "src" / "visrssi")
        expected = {str(p.relative_to(REPO_ROOT)) for p in modules}
        assert expected and expected == set(job.code), job.rule
