"""The engine package is self-contained: it runs as a vendored copy under another name."""

import ast
import pathlib
import shutil
import subprocess
import sys

PKG = pathlib.Path(__file__).resolve().parents[2] / "eme_cosim"
ALLOWED_TOP = {"numpy", "scipy", "math", "bisect", "json", "pathlib", "os", "cProfile",
               "pstats", "time", "argparse", "collections", "csv", "dataclasses", "typing",
               "importlib", "ctypes", "logging", "threading"}


def test_engine_imports_only_relative_numpy_scipy_stdlib():
    for path in (PKG / "engine").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    assert alias.name.split(".")[0] in ALLOWED_TOP, (path, alias.name)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                assert node.module.split(".")[0] in ALLOWED_TOP, (path, node.module)


def test_vendored_copy_runs(tmp_path, repo_root):
    dest = tmp_path / "vendored_xyz"
    dest.mkdir()
    (dest / "__init__.py").write_text("")
    shutil.copy(PKG / "errors.py", dest / "errors.py")
    for sub in ("data", "engine"):
        shutil.copytree(PKG / sub, dest / sub, ignore=shutil.ignore_patterns("__pycache__"))
    code = ("import sys; sys.modules.pop('eme_cosim', None)\n"
            "from vendored_xyz.engine import load_turbofan\n"
            f"e = load_turbofan(models_dir={str(repo_root / 'models')!r})\n"
            "op = e.steady_state(2.0, 0.29)\n"
            "assert 'eme_cosim' not in sys.modules, 'vendored copy imported eme_cosim'\n"
            "print(op['n_HC'])\n")
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"})
    assert res.returncode == 0, res.stderr
    assert 12000 < float(res.stdout) < 14000
