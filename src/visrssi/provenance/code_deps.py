"""The package modules a rule script runs, so that both tools rerun a job when its code changes.

Snakemake tracks a rule's script but not what the script imports; DVC tracks only the deps
dvc.yaml lists. `add_code_inputs` gives every rule with a script a named input `code`: the
`visrssi` modules the script imports, followed transitively. Snakemake then reruns the job when one
of them changes, and `visrssi dvc-sync` lists the same files, read from that input, as the stage's
deps. Imports made by name at run time (`importlib.import_module`) are not seen.
"""

from __future__ import annotations

import os
import re
from functools import cache
from pathlib import Path

from visrssi.core.paths import PACKAGE_DIR

PACKAGE = "visrssi"
CODE_INPUT = "code"


def package_source(project: Path) -> Path:
    """The `visrssi` source the project's jobs run: the project's own `src/visrssi` when it has one
    (a checkout, installed editable or not: that is what an edit changes), else the installed package.
    """
    checkout = Path(project) / "src" / PACKAGE
    if (checkout / "__init__.py").is_file():
        return checkout
    return PACKAGE_DIR


# `from visrssi.x import a, b` (parenthesised over lines, or not) and `import visrssi.x, visrssi.y`.
# A regex rather than `ast`: parsing the package's modules cost about 0.25 s on every Snakemake start.
# A match inside a string only adds a dependency, which can cost a rerun but never skip one.
_FROM = re.compile(r"^[ \t]*from[ \t]+(visrssi(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n]*)", re.M)


@cache
def _package_files(package_dir: Path) -> frozenset[Path]:
    """The package's modules, listed once: checking each imported name's candidates on disk was
    about a thousand file checks per Snakemake start."""
    return frozenset(package_dir.rglob("*.py"))


@cache
def _imports(module: Path, package_dir: Path) -> frozenset[Path]:
    """The package files `module` imports directly (read once per file, however many rules use it)."""
    text = module.read_text()
    names = []
    for source, imported in _FROM.findall(text):
        names.append(source)
        names += [f"{source}.{n.split()[0]}" for n in imported.split("#")[0].strip("()").split(",")
                  if n.split()]
    for line in _IMPORT.findall(text):
        names += [n.split()[0] for n in line.split("#")[0].split(",") if n.split()]
    found = set()
    files = _package_files(package_dir)
    for name in names:
        parts = name.split(".")
        if parts[0] != PACKAGE:
            continue
        base = package_dir.joinpath(*parts[1:])
        found.update(c for c in (base.with_suffix(".py"), base / "__init__.py") if c in files)
    return frozenset(found)


def module_deps(script: Path, package_dir: Path) -> list[Path]:
    """The package modules `script` imports, followed transitively, with their packages' __init__."""
    found: set[Path] = set()
    pending = [Path(script)]
    while pending:
        for module in _imports(pending.pop(), package_dir) - found:
            found.add(module)
            pending.append(module)
    # importing a module runs its package's __init__ too
    files = _package_files(package_dir)
    inits = {p.parent / "__init__.py" for p in found if p.parent / "__init__.py" in files}
    return sorted(found | inits)


def relative(path: Path, project: Path) -> str:
    """`path` relative to the project when it lies inside, as dvc.yaml needs; absolute otherwise.
    Both are resolved already: resolving each of a workflow's few hundred code paths cost a quarter
    of a second at every Snakemake start."""
    return os.path.relpath(path, project) if path.is_relative_to(project) else str(path)


def add_code_inputs(workflow) -> None:
    """Give every rule that runs a script the named input `code` (called once all rules exist).

    The package is looked up next to the Snakefile; the paths are relative to the working directory,
    as every other input is.
    """
    package_dir = package_source(Path(workflow.basedir)).resolve()
    workdir = Path.cwd().resolve()
    for rule in workflow.rules:
        if rule.script is None:
            continue
        script = Path(rule.basedir.get_path_or_uri(secret_free=True)) / rule.script
        code = [relative(p, workdir) for p in module_deps(script, package_dir)]
        if rule.input_modifier is None:  # a rule without inputs of its own has none yet
            rule.input_modifier = workflow.modifier.path_modifier
        rule.set_input(**{CODE_INPUT: code})
