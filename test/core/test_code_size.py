"""Short units: in the non-test code no function or method over 120 lines, no module over 650 lines.

Pure AST and line counts: the modules are read as text, never imported.
"""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: the folders of non-test code (the package, the worlds, the scripts, the benchmarks)
CODE_DIRS = ("repatt_ros", "sim_world", "scripts", "bench")
MAX_FUNCTION_LINES = 120
MAX_MODULE_LINES = 650


def code_files() -> list[Path]:
    return sorted(p for d in CODE_DIRS for p in (ROOT / d).rglob("*.py")
                  if "__pycache__" not in p.parts)


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int, int]]:
    """Return (qualified name, first line, lines) of every function longer than ``limit`` lines.

    Functions and methods, from ``def`` to the last line; nested functions count inside their
    parent too.
    """
    out = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            name = prefix
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}."
                if not isinstance(child, ast.ClassDef):
                    n = child.end_lineno - child.lineno + 1
                    if n > limit:
                        out.append((name[:-1], child.lineno, n))
            visit(child, name)

    visit(ast.parse(source), "")
    return out


def test_the_checker_sees_the_code_and_flags_a_long_function():
    files = {p.relative_to(ROOT).as_posix() for p in code_files()}
    for known in ("repatt_ros/core/policy.py", "repatt_ros/tools/swarm/cli.py",
                  "repatt_ros/tools/experiments/reports/cells.py", "bench/engine.py"):
        assert known in files
    body = [f"        x{i} = {i}" for i in range(MAX_FUNCTION_LINES)]
    src = "\n".join(["class A:", "    def long(self):", *body, "        return 0", "",
                     "def short():", "    return 1", ""])
    assert long_functions(src) == [("A.long", 2, MAX_FUNCTION_LINES + 2)]
    assert long_functions(src, limit=MAX_FUNCTION_LINES + 2) == []


def test_no_function_or_method_over_120_lines():
    offenders = [f"{p.relative_to(ROOT)}:{line} {name} ({n} lines)"
                 for p in code_files() for name, line, n in long_functions(p.read_text())]
    assert not offenders, f"functions over {MAX_FUNCTION_LINES} lines: " + "; ".join(offenders)


def test_no_module_over_650_lines():
    offenders = [f"{p.relative_to(ROOT)} ({n} lines)" for p in code_files()
                 if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES]
    assert not offenders, f"modules over {MAX_MODULE_LINES} lines: " + "; ".join(offenders)
