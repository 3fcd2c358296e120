"""What `cosim build-fmu` reads in a model's sources before it builds them: the mistakes that
would otherwise build an FMU that fails on every host, or end the build in a traceback, each
stopped here with one line naming the file, the line and the fix.

- a syntax error in the script or in any of its modules;
- a module the sources import that the FMU would not carry: one beside them that the command
  does not name (the FMU carries what it is given, as pythonfmu's project files: nothing private
  travels unasked), or an installed package that no ``--requirements`` brings (a default FMU runs
  in whichever CPython its host has, where the package may be missing; a self-contained one only
  in what it carries).  ``--site-packages`` takes this machine's packages: nothing is asked then.
  An import inside a ``try`` that catches ImportError is the model's own fallback and is left to
  it (PythonFMU's mldemo builds without TensorFlow so);
- a ``do_step`` that can end without a value, which pythonfmu's library (and ours) answers as a
  refused step (fmi2Discard), every time it ends so.

Everything is read from the sources (ast), none of them is run: an import inside a function is
checked as one at the top.
"""
from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

from ..master.errors import UsageError

CARRIED = ("pythonfmu", "pythonfmu3", "__future__")  # the FMU carries PythonFMU's Python part itself
GUARDS = ("ImportError", "ModuleNotFoundError", "Exception", "BaseException")


def sources(script: Path, files: list[Path]) -> list[Path]:
    """The script and every Python file of the modules and packages among ``files``."""
    out = [script]
    for file in files:
        if file.is_file() and file.suffix == ".py":
            out.append(file)
        elif file.is_dir() and (file / "__init__.py").is_file():
            out += sorted(p for p in file.rglob("*.py") if "__pycache__" not in p.parts)
    return out


def parsed(path: Path) -> ast.Module:
    """``path``'s syntax tree, or a UsageError saying where its syntax is wrong, as Python would."""
    try:
        return ast.parse(path.read_bytes(), str(path))
    except SyntaxError as exc:
        text = f": {exc.text.strip()!r}" if exc.text and exc.text.strip() else ""
        raise UsageError(f"{str(path)!r}, line {exc.lineno}: SyntaxError: {exc.msg}{text}") from None
    except ValueError as exc:  # source code with a null byte
        raise UsageError(f"{str(path)!r}: {exc}") from None


def _guarded(tree: ast.Module) -> set[int]:
    """The ids of the import nodes inside a ``try`` whose handlers catch a failed import."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Try) and any(_catches_import_error(h) for h in node.handlers):
            out |= {id(inner) for statement in node.body for inner in ast.walk(statement)}
    return out


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    if handler.type is None:
        return True
    names = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any((n.id if isinstance(n, ast.Name) else getattr(n, "attr", None)) in GUARDS for n in names)


def imported(tree: ast.Module) -> list[tuple[str, int]]:
    """(top-level module, line) of every absolute import in ``tree`` that no ``try`` guards:
    ``import a.b``, ``from a import b``, ``importlib.import_module("a")``."""
    guarded = _guarded(tree)
    out = []
    for node in ast.walk(tree):
        if id(node) in guarded:
            continue
        if isinstance(node, ast.Import):
            out += [(alias.name.split(".")[0], node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.module.split(".")[0], node.lineno))
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) and \
                isinstance(node.args[0].value, str) and not node.args[0].value.startswith(".") and \
                (node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", None)) == "import_module":
            out.append((node.args[0].value.split(".")[0], node.lineno))
    return sorted(out, key=lambda item: item[1])


def _beside(name: str, folder: Path) -> Path | None:
    for candidate in (folder / f"{name}.py", folder / name):
        if candidate.is_file() or (candidate.is_dir() and any(candidate.glob("*.py"))):
            return candidate
    return None


def _distribution(name: str) -> str:
    """`` (the distribution X)`` when the module's distribution has another name (yaml: PyYAML)."""
    from importlib.metadata import packages_distributions

    names = packages_distributions().get(name, [])
    return f" (the distribution {names[0]})" if names and names[0].lower().replace("-", "_") != name.lower() else ""


def check_imports(trees: dict[Path, ast.Module], script: Path, bundled: tuple[str, ...], provided: set[str],
                  self_contained: bool = False, site_packages: bool = False) -> None:
    """A UsageError for the first module the sources import that the FMU would not carry:
    ``bundled``, the modules of the files given; ``provided``, the top-level modules its
    requirements installed; with ``site_packages`` whatever is installed here."""
    given = f"cosim build-fmu {script.name} ..."
    for path, tree in trees.items():
        for name, line in imported(tree):
            if name in bundled or name in provided or name in CARRIED or name in sys.stdlib_module_names:
                continue
            where = f"{str(path)!r}, line {line}, imports {name!r}"
            found = _beside(name, path.parent)
            if found is not None:
                raise UsageError(f"{where} ({found.name} beside it), which the FMU would not carry: name it after the script "
                                 f"({given} {found.name}), as every module the model imports")
            if importlib.util.find_spec(name) is None:
                raise UsageError(f"{where}, which is neither among the files given, nor in the standard library, nor installed "
                                 "here: name its file after the script, or its package in a --requirements file")
            if site_packages:
                continue
            package = f"{name!r}{_distribution(name)}"
            if self_contained:
                raise UsageError(f"{where}, which the FMU would not carry: a self-contained FMU runs only what it carries; name "
                                 f"{package} in a --requirements file")
            raise UsageError(f"{where}, which the FMU would not carry: it runs in whichever CPython 3.10+ its host has, where "
                             f"{name!r} may be missing. Carry it: name {package} in a --requirements file (a package with "
                             "compiled code, such as NumPy, with --self-contained), or take this machine's packages where "
                             "the FMU runs here with --site-packages")


def provided_modules(carried: dict[str, bytes], site: str) -> set[str]:
    """The top-level modules among the requirement entries ``carried`` (under ``site``, or one of
    its per-Python folders cp3M-<platform>)."""
    out = set()
    for name in carried:
        if not name.startswith(site + "/"):
            continue
        parts = name[len(site) + 1:].split("/")
        if parts[0].startswith("cp3") and len(parts) > 1:
            parts = parts[1:]
        top = parts[0]
        if top.endswith((".dist-info", ".egg-info", ".data", ".pth")):
            continue
        out.add(top.split(".")[0])
    return out


def _falls_off(body: list[ast.stmt]) -> bool:
    """Whether running ``body`` can reach its end: told only where the syntax alone says so (a
    loop or a ``match`` at the end is taken not to), so that no good model is refused."""
    if not body:
        return True
    last = body[-1]
    if isinstance(last, (ast.Return, ast.Raise)):
        return False
    if isinstance(last, ast.If):
        return _falls_off(last.body) or _falls_off(last.orelse)
    if isinstance(last, (ast.With, ast.AsyncWith)):
        return _falls_off(last.body)
    if isinstance(last, ast.Try):
        if last.finalbody and not _falls_off(last.finalbody):
            return False
        return _falls_off(last.orelse or last.body) or any(_falls_off(h.body) for h in last.handlers)
    if isinstance(last, (ast.For, ast.AsyncFor, ast.While, ast.Match)):
        return False
    return True


def _bare_returns(function: ast.FunctionDef) -> list[int]:
    """The lines of ``return`` and ``return None`` in ``function`` itself (not in a function it defines)."""
    out, stack = [], list(function.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, ast.Return) and (node.value is None or (isinstance(node.value, ast.Constant) and node.value.value is None)):
            out.append(node.lineno)
        stack += list(ast.iter_child_nodes(node))
    return sorted(out)


def check_do_step(tree: ast.Module, script: Path) -> None:
    """A UsageError for a ``do_step`` of a class of the script that can end without a value."""
    for cls in (node for node in tree.body if isinstance(node, ast.ClassDef)):
        for function in (node for node in cls.body if isinstance(node, ast.FunctionDef) and node.name == "do_step"):
            lines = _bare_returns(function)
            if lines:
                how = f"returns None at line {lines[0]}"
            elif _falls_off(function.body):
                how = f"can end without a return (line {function.body[-1].end_lineno})"
            else:
                continue
            raise UsageError(f"{str(script)!r}, line {function.lineno}: {cls.name}.do_step {how}, which refuses the step "
                             "(fmi2Discard) each time, as pythonfmu has it: return True for a step taken (False to refuse it)")
