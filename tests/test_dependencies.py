"""Dependencies by role: the solver needs only pyproject's ``dependencies``; the references and the report
(``reference/``, ``verification/``) add the ``verification`` extra; the tests add the ``test`` extra."""

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
FIRST_PARTY = {"sph", "reference", "verification", "conftest"}

#: Distribution name of an import name, where the two differ (others: the import name itself).
DISTRIBUTION = {"skfem": "scikit-fem", "yaml": "pyyaml", "PIL": "pillow", "sklearn": "scikit-learn"}

#: Modules of the verification extra that importing the solver must not load.
VERIFICATION_ONLY = ("skfem", "fipy", "weasyprint", "matplotlib", "jinja2")


def normalise(name):
    """PEP 503 form of a distribution name: 'Scikit_FEM' -> 'scikit-fem'."""
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_name(requirement):
    """Distribution name of a requirement string: 'scipy>=1.12' -> 'scipy', 'x[extra]; marker' -> 'x'."""
    return normalise(re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement).group(1))


def declared():
    """Distribution names of ``dependencies`` and of each extra, from pyproject.toml."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project.get("optional-dependencies", {})
    return ({requirement_name(r) for r in project["dependencies"]},
            {name: {requirement_name(r) for r in requirements} for name, requirements in extras.items()})


def third_party_imports(*folders):
    """Distribution name -> files importing it, for every absolute import (also inside functions) in the
    folders' .py files that is neither the standard library nor one of this project's packages."""
    found = {}
    for folder in folders:
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.Import):
                    names = [alias.name for alias in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    root = name.split(".")[0]
                    if root in sys.stdlib_module_names or root in FIRST_PARTY:
                        continue
                    distribution = normalise(DISTRIBUTION.get(root, root))
                    found.setdefault(distribution, set()).add(str(path.relative_to(ROOT)))
    return found


def test_the_solver_declares_exactly_what_it_imports():
    dependencies, _ = declared()
    imported = third_party_imports("sph")
    undeclared = {name: sorted(files) for name, files in imported.items() if name not in dependencies}
    assert not undeclared, f"imported by sph but not in pyproject's dependencies: {undeclared}"
    unused = sorted(dependencies - set(imported))
    assert not unused, f"in pyproject's dependencies but not imported by sph (move them to an extra): {unused}"


def test_references_and_report_need_only_the_verification_extra():
    dependencies, extras = declared()
    imported = third_party_imports("reference", "verification")
    undeclared = {name: sorted(files) for name, files in imported.items()
                  if name not in dependencies | extras["verification"]}
    assert not undeclared, f"imported by reference/ or verification/, declared nowhere: {undeclared}"
    unused = sorted(extras["verification"] - set(imported))
    assert not unused, f"in the verification extra but imported by neither reference/ nor verification/: {unused}"


def test_the_test_extra_includes_the_verification_extra():
    dependencies, extras = declared()
    test_extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["test"]
    assert "sph-erosion[verification]" in test_extra, "[test] must include the verification extra"
    available = dependencies | extras["verification"] | extras["test"]
    imported = third_party_imports("tests")
    undeclared = {name: sorted(files) for name, files in imported.items() if name not in available}
    assert not undeclared, f"imported by tests/ but not installed by [test]: {undeclared}"


#: Run in a fresh interpreter: import sph and every submodule, then report which of argv's modules are loaded.
IMPORT_EVERYTHING = """
import json, pkgutil, sys
import sph
names = [module.name for module in pkgutil.walk_packages(sph.__path__, "sph.")]
for name in names:
    __import__(name)
loaded = sorted(name for name in sys.argv[1:] if name in sys.modules)
print(json.dumps({"sph": sph.__file__, "modules": len(names), "loaded": loaded}))
"""


def test_importing_the_solver_loads_no_verification_package():
    completed = subprocess.run([sys.executable, "-c", IMPORT_EVERYTHING, *VERIFICATION_ONLY], capture_output=True,
                               text=True, cwd=ROOT, timeout=600)
    assert completed.returncode == 0, completed.stderr
    report = json.loads(completed.stdout.strip().splitlines()[-1])
    assert Path(report["sph"]).is_relative_to(ROOT / "sph"), report  # this checkout's sph
    assert report["modules"] > 20, report  # the walk found the submodules
    assert report["loaded"] == [], f"importing sph and its submodules loaded {report['loaded']}"
