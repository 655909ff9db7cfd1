"""The package modules a rule script runs, found from its imports, and their digest per script."""

from pathlib import Path

from visrssi.provenance.code_deps import module_deps
from visrssi.provenance.code_digests import SCRIPTS_DIR, digest_path, read_digest, write_digests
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


def project(tmp_path: Path) -> Path:
    """A project with the package fixture as src/visrssi and two rule scripts."""
    package(tmp_path / "src")
    scripts = tmp_path / SCRIPTS_DIR
    scripts.mkdir(parents=True)
    (scripts / "one.py").write_text("from visrssi import a\n")
    (scripts / "two.py").write_text("from visrssi import b\n")
    return tmp_path


def test_a_digest_changes_with_exactly_the_modules_its_script_runs(tmp_path):
    root = project(tmp_path)
    write_digests(root)
    one, two = (root / digest_path(f"{SCRIPTS_DIR}/{name}.py") for name in ("one", "two"))
    assert set(read_digest(one)) == {f"src/visrssi/{m}.py" for m in
                                     ("__init__", "a", "b", "c", "sub/__init__", "sub/d")}
    assert set(read_digest(two)) == {"src/visrssi/__init__.py", "src/visrssi/b.py"}
    before = {p: (p.read_text(), p.stat().st_mtime_ns) for p in (one, two)}
    (root / "src/visrssi/sub/e.py").write_text("E = 1\n")  # imported by neither script
    (root / "src/visrssi/c.py").write_text("C = 1\n")  # run by one.py only
    write_digests(root)
    assert one.read_text() != before[one][0]
    # an unchanged digest is left as it was, so that nothing downstream of it looks new
    assert (two.read_text(), two.stat().st_mtime_ns) == before[two]
    (root / SCRIPTS_DIR / "two.py").unlink()
    write_digests(root)
    assert not two.exists()
