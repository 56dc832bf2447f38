"""The import structure: roadsurf's module graph has no circle, vbi_backends uses public names.

Imports are read with :mod:`ast` from the source (every ``import`` statement,
at module level, inside functions and under ``if TYPE_CHECKING:`` alike), so a
circle hidden by a lazy import counts as a circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RS = ROOT / "roadsurf"
VBI = ROOT / "vbi_backends"


def _module_name(path: Path, package_root: Path) -> str:
    rel = path.relative_to(package_root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, package_root: Path) -> list[tuple[str, list[str], int]]:
    """``(absolute module, imported names, line)`` of every import statement in ``path``."""
    mod = _module_name(path, package_root)
    is_pkg = path.name == "__init__.py"
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((a.name, [], node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".")
                base = base if is_pkg else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, [a.name for a in node.names], node.lineno))
    return out


def _graph(package_root: Path) -> dict[str, set[str]]:
    """Module -> roadsurf modules it imports (``from . import io`` counts as roadsurf.io)."""
    files = sorted(package_root.rglob("*.py"))
    modules = {_module_name(f, package_root) for f in files}
    graph: dict[str, set[str]] = {}
    for f in files:
        me = _module_name(f, package_root)
        deps = set()
        for target, names, _ in _imports(f, package_root):
            subs = {f"{target}.{n}" for n in names} & modules  # "from . import io"
            deps |= subs
            if target in modules and (not names or len(subs) < len(names)):
                deps.add(target)  # a name defined in the module itself
        # a package's own __init__ is imported with any of its submodules: only the
        # edges written in the files count, so drop the implicit parent edges
        graph[me] = deps - {me}
    return graph


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return [*stack[stack.index(m):], m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_cycle_finder_finds_a_lazy_circle(tmp_path):
    # the checker itself: a circle closed by an import inside a function is found
    pkg = tmp_path / "pk"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .a import x\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from .d import y\n")
    (pkg / "d.py").write_text("import pk.c\n")
    g = _graph(pkg)
    assert g["pk.a"] == {"pk.b"} and g["pk.b"] == {"pk.a"}
    assert _find_cycle(g) == ["pk.a", "pk.b", "pk.a"]
    del g["pk.a"]
    assert _find_cycle(g) == ["pk.c", "pk.d", "pk.c"]  # TYPE_CHECKING imports count too


def test_roadsurf_import_graph_has_no_cycle():
    g = _graph(RS)
    # the package __init__ imports everything and nothing imports it back
    # (a module importing "roadsurf" itself would close a circle through it)
    assert _find_cycle(g) is None, " -> ".join(_find_cycle(g) or [])


def test_data_types_below_io_and_plot():
    g = _graph(RS)
    data = {"roadsurf.psd", "roadsurf.profiles", "roadsurf.surface", "roadsurf.tracks",
            "roadsurf.coherence", "roadsurf.isotropic", "roadsurf.files", "roadsurf.checks",
            "roadsurf.surface.fft", "roadsurf.surface.randomization",
            "roadsurf.surface.sampled", "roadsurf.surface.generate", "roadsurf.profiles.fft1d",
            "roadsurf.profiles.harmonic", "roadsurf.profiles.sampled",
            "roadsurf.profiles.generate", "roadsurf.coherence.semi_analytical",
            "roadsurf.coherence.closed_forms", "roadsurf.coherence.estimation",
            "roadsurf.coherence.fit"}
    for m in sorted(data):
        assert not {d for d in g[m] if d.split(".")[:2] == ["roadsurf", "io"]}, \
            f"{m} imports roadsurf.io"
        assert "roadsurf.cli" not in g[m] and "roadsurf.clitools" not in g[m], m
    # the bottom layers: checks, then paths (atomic writes), the ERD format, files
    assert g["roadsurf.files"] <= {"roadsurf.checks", "roadsurf.paths", "roadsurf.erd"}
    assert g["roadsurf.erd"] <= {"roadsurf.paths"}
    assert g["roadsurf.paths"] == set()
    assert g["roadsurf.checks"] == set()
    # plots take data: plot imports spectra only, never the data modules
    assert g["roadsurf.plot"] <= {"roadsurf.psd", "roadsurf.isotropic", "roadsurf.paths"}, \
        g["roadsurf.plot"]


def _top_level_names(tree: ast.Module) -> tuple[list[str], set[str], dict[str, str]]:
    """``(__all__, names defined here, imported name -> source module)`` of a module."""
    public: list[str] = []
    defined: set[str] = set()
    imported: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defined.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                names = t.elts if isinstance(t, ast.Tuple) else [t]   # a, b = 1, 2
                defined.update(n.id for n in names if isinstance(n, ast.Name))
                if isinstance(t, ast.Name) and t.id == "__all__":
                    public = list(ast.literal_eval(node.value))
        elif isinstance(node, ast.ImportFrom):
            for a in node.names:
                imported[a.asname or a.name] = "." * node.level + (node.module or "")
    return public, defined, imported


@pytest.mark.parametrize("path", sorted(RS.rglob("*.py")), ids=lambda p: str(p.relative_to(RS)))
def test_each_public_name_has_one_home(path):
    # a module's __all__ lists only what it defines (no re-export: one home per name);
    # a subpackage's face (__init__) re-exports only its own modules' names
    public, defined, imported = _top_level_names(ast.parse(path.read_text(encoding="utf-8")))
    if path.name != "__init__.py":
        assert not [n for n in public if n not in defined], path
    elif path.parent != RS:
        own = [n for n in public if imported.get(n, "").startswith(".")
               and not imported[n].startswith("..")]
        assert own == public, f"{path}: names not from its own modules: {set(public) - set(own)}"


#: the documented compatibility face of the builder layer (DESIGN.md names ``registry``)
VBI_FACES = {"registry.py"}


@pytest.mark.parametrize("path", sorted(VBI.rglob("*.py")), ids=lambda p: str(p.relative_to(VBI)))
def test_each_vbi_backends_name_has_one_home(path):
    # a module's __all__ lists only what it defines; the package faces (__init__) and the
    # documented registry face re-export
    if path.name == "__init__.py" or path.relative_to(VBI).as_posix() in VBI_FACES:
        return
    public, defined, _ = _top_level_names(ast.parse(path.read_text(encoding="utf-8")))
    assert not [n for n in public if n not in defined], \
        f"{path.relative_to(ROOT)} re-exports {[n for n in public if n not in defined]}"


def test_vbi_backends_faces_export_names_of_their_homes():
    # a class or function a face re-exports is public in the module that defines it
    import importlib

    for path in sorted(VBI.rglob("__init__.py")):
        face = importlib.import_module(_module_name(path, VBI))
        for name in getattr(face, "__all__", ()):
            obj = getattr(face, name)
            if not (isinstance(obj, type) or callable(obj)) or obj.__module__ == face.__name__:
                continue
            home = importlib.import_module(obj.__module__)
            assert name in getattr(home, "__all__", ()), \
                f"{face.__name__}.{name}: not in the __all__ of its home {home.__name__}"


def _is_private(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("."))


@pytest.mark.parametrize("path", sorted(VBI.rglob("*.py")), ids=lambda p: str(p.relative_to(VBI)))
def test_vbi_backends_imports_only_public_roadsurf_names(path):
    bad = []
    for target, names, line in _imports(path, VBI):
        if target != "roadsurf" and not target.startswith("roadsurf."):
            continue
        if _is_private(target):
            bad.append(f"line {line}: module {target}")
        bad.extend(f"line {line}: {target}.{n}" for n in names if n.startswith("_"))
    # attribute access such as rs._x or roadsurf.profiles._seed_record
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                and not node.attr.startswith("__")
                and isinstance(node.value, ast.Name) and node.value.id in ("rs", "roadsurf")):
            bad.append(f"line {node.lineno}: {node.value.id}.{node.attr}")
    assert not bad, f"{path.relative_to(ROOT)} uses private roadsurf names: {bad}"


def test_subpackages_re_export_their_modules():
    # the subpackage roadsurf.surface: fft, randomization, sampled, generate; its face
    # re-exports their names, and the generators' layers do not import it back
    import importlib

    old = importlib.import_module("roadsurf.surface")
    for name in ("DEFAULT_MODES", "DEFAULT_PAD", "METHODS", "FFTPlan", "Modes", "Surface",
                 "cell_variances", "evaluate_modes", "fft_plan", "fft_surface",
                 "random_modes", "surface", "surface_at"):
        assert hasattr(old, name), name
    assert old.fft_plan is importlib.import_module("roadsurf.surface.fft").fft_plan
    rnd = importlib.import_module("roadsurf.surface.randomization")
    assert old.random_modes is rnd.random_modes
    g = _graph(RS)
    low = (g["roadsurf.surface.fft"] | g["roadsurf.surface.randomization"]
           | g["roadsurf.surface.sampled"])
    assert not low & {"roadsurf.surface", "roadsurf.surface.generate"}
    # the subpackage roadsurf.profiles: fft1d, harmonic, sampled, generate; its face
    # re-exports their names, and the lower modules do not import the generator
    prof = importlib.import_module("roadsurf.profiles")
    for name in ("AMPLITUDES", "FFT_PAD_CYCLES", "HARMONICS_PER_OCTAVE", "METHODS", "FFTGrid",
                 "Profile", "SampledRoad", "bin_variances", "check_sampling", "fft_grid",
                 "fft_synthesize", "harmonic_bins", "harmonic_synthesize", "profile",
                 "spectral_noise"):
        assert hasattr(prof, name), name
    assert prof.fft_grid is importlib.import_module("roadsurf.profiles.fft1d").fft_grid
    low = (g["roadsurf.profiles.fft1d"] | g["roadsurf.profiles.harmonic"]
           | g["roadsurf.profiles.sampled"])
    assert not low & {"roadsurf.profiles", "roadsurf.profiles.generate"}
    # the subpackage roadsurf.coherence: semi_analytical, closed_forms, estimation, fit
    coh = importlib.import_module("roadsurf.coherence")
    for name in ("CLIP_TOLERANCE", "CoherenceEstimate", "CoherenceFit", "coherence",
                 "coherence_models", "cross_psd", "estimate_coherence", "fit_coherence",
                 "get_model", "matern_coherence"):
        assert hasattr(coh, name), name
    low = (g["roadsurf.coherence.semi_analytical"] | g["roadsurf.coherence.closed_forms"]
           | g["roadsurf.coherence.estimation"])
    assert not low & {"roadsurf.coherence", "roadsurf.coherence.fit"}
