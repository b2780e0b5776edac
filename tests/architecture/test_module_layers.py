"""The modules' layering: docs/architecture.md's picture against the build targets' declared dependencies,
and every #include in core/ against the picture (a second method, read from the sources)."""
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "core"
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def documented_edges(text):
    """{(module, dependency)} from the "Layers" paragraph: chains `a` ← `b` ← `c` separated by ';'
    (b depends on a, c on b). The chain of the runtime core, c_api and hosts is not a module chain."""
    section = text.split("## Layers", 1)[1].lstrip("\n").split("\n\n", 1)[0]
    edges = set()
    for chain in section.split(";"):
        names = re.findall(r"`([a-z_]+)`", chain)
        if len(names) < 2 or "←" not in chain or re.search(r"runtime\s+core", chain):
            continue
        edges |= {(upper, lower) for lower, upper in zip(names, names[1:])}
    return edges


def built_edges(text):
    """{(module, dependency)} from <build>/core/module_graph.txt ("rig: blend" per line)."""
    edges, modules = set(), set()
    for line in text.splitlines():
        if ":" in line:
            module, dependencies = line.split(":", 1)
            modules.add(module.strip())
            edges |= {(module.strip(), d) for d in dependencies.split()}
    return modules, edges


def closure(edges, module):
    seen, todo = {module}, [module]
    while todo:
        for upper, lower in edges:
            if upper == todo[-1] and lower not in seen:
                seen.add(lower)
                todo.append(lower)
                break
        else:
            todo.pop()
    return seen


DOCUMENTED = documented_edges((ROOT / "docs" / "architecture.md").read_text(encoding="utf-8"))
MODULES = sorted({m for edge in DOCUMENTED for m in edge})


def test_the_picture_reads_as_the_layers_it_names():
    # The paragraph's own words, parsed: a fixed expectation for the parser.
    assert documented_edges("## Layers\n\n`base` ← `image` ← `color`; `image` ← `rig`; the runtime core ← "
                            "`c_api` ← hosts.\n") == {("image", "base"), ("color", "image"), ("rig", "image")}
    assert MODULES == ["base", "blend", "color", "geometry", "image", "rig", "spectral"]


def test_the_picture_is_the_targets():
    graph = os.environ.get("PERFUSE_MODULE_GRAPH")
    if not graph or not Path(graph).exists():
        pytest.skip("PERFUSE_MODULE_GRAPH (<build>/core/module_graph.txt) is not set; ctest sets it")
    modules, edges = built_edges(Path(graph).read_text())
    assert sorted(modules) == MODULES
    assert edges == DOCUMENTED, (f"in the targets, not in docs/architecture.md: {sorted(edges - DOCUMENTED)}; "
                                 f"in docs/architecture.md, not in the targets: {sorted(DOCUMENTED - edges)}")


def includes_out_of_layer(module):
    """'file:line: include' for every include in the module's sources and public headers that names a
    module it may not see or reaches into another folder by a relative path."""
    visible = closure(DOCUMENTED, module)
    found = []
    for folder in (CORE / "src" / module, CORE / "include" / "perfuse" / module):
        for path in sorted(folder.rglob("*")):
            if path.suffix not in (".h", ".cpp", ".in"):
                continue
            text = path.read_text(encoding="utf-8")
            for match in INCLUDE.finditer(text):
                target = match.group(1)
                line = text.count("\n", 0, match.start()) + 1
                other = re.match(r"perfuse/([a-z_]+)/", target)
                if target.startswith("..") or (other and other.group(1) not in visible):
                    found.append(f"{path.relative_to(ROOT)}:{line}: {target}")
    return found


@pytest.mark.parametrize("module", MODULES)
def test_a_module_includes_only_its_own_and_lower_headers(module):
    assert includes_out_of_layer(module) == []


def test_the_include_check_sees_an_upward_include(tmp_path, monkeypatch):
    # A scratch core with image including rig, and blend reaching into image's private folder.
    for folder in ("src/image", "src/blend", "include/perfuse/image", "include/perfuse/blend"):
        (tmp_path / "core" / folder).mkdir(parents=True)
    (tmp_path / "core/src/image/map.cpp").write_text('#include "perfuse/base/error.h"\n#include "perfuse/rig/rig.h"\n')
    (tmp_path / "core/src/blend/match.cpp").write_text('#include "../image/io_common.h"\n')
    monkeypatch.setattr(__import__(__name__), "CORE", tmp_path / "core")
    monkeypatch.setattr(__import__(__name__), "ROOT", tmp_path)
    assert includes_out_of_layer("image") == ["core/src/image/map.cpp:2: perfuse/rig/rig.h"]
    assert includes_out_of_layer("blend") == ["core/src/blend/match.cpp:1: ../image/io_common.h"]
