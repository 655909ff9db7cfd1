"""The package modules a rule script runs, so that both tools rerun a job when its code changes.

Snakemake tracks a rule's script but not what the script imports; DVC tracks only the deps
dvc.yaml lists. `add_code_inputs` gives every rule with a script a named input `code`: the
`visrssi` modules the script imports, followed transitively. Snakemake then reruns the job when one
of them changes, and `visrssi dvc-sync` lists the same files as the stage's deps, since it copies
each job's inputs.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

from visrssi.paths import PACKAGE_DIR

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


def module_deps(script: Path, package_dir: Path) -> list[Path]:
    """The package modules `script` imports, followed transitively, with their packages' __init__."""
    found: set[Path] = set()
    pending = [Path(script)]
    while pending:
        tree = ast.parse(pending.pop().read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for name in names:
                parts = name.split(".")
                if parts[0] != PACKAGE:
                    continue
                base = package_dir.joinpath(*parts[1:])
                for candidate in (base.with_suffix(".py"), base / "__init__.py"):
                    if candidate.is_file() and candidate not in found:
                        found.add(candidate)
                        pending.append(candidate)
    # importing a module runs its package's __init__ too
    inits = {p.parent / "__init__.py" for p in found if (p.parent / "__init__.py").is_file()}
    return sorted(found | inits)


def _relative(path: Path, project: Path) -> str:
    """`path` relative to the project when it lies inside, as dvc.yaml needs; absolute otherwise."""
    path, project = path.resolve(), project.resolve()
    return os.path.relpath(path, project) if path.is_relative_to(project) else str(path)


def add_code_inputs(workflow) -> None:
    """Give every rule that runs a script the named input `code` (called once all rules exist).

    The package is looked up next to the Snakefile; the paths are relative to the working directory,
    as every other input is.
    """
    package_dir = package_source(Path(workflow.basedir))
    workdir = Path.cwd()
    for rule in workflow.rules:
        if rule.script is None:
            continue
        script = Path(rule.basedir.get_path_or_uri(secret_free=True)) / rule.script
        code = [_relative(p, workdir) for p in module_deps(script, package_dir)]
        if rule.input_modifier is None:  # a rule without inputs of its own has none yet
            rule.input_modifier = workflow.modifier.path_modifier
        rule.set_input(**{CODE_INPUT: code})
