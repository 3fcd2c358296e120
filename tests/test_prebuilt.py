"""The prebuilt libraries (cosim/toolchain/prebuilt.py): the package's files are the build of
today's sources with the pinned zig, byte for byte; each is an ELF of its folder's architecture
whose glibc needs are at most 2.17; FMUs carry them as they are; nothing is compiled to build or
run anything (see also tests/test_no_compiler.py)."""
import re
import zipfile
from pathlib import Path

import pytest
from elftools.elf.elffile import ELFFile
from elftools.elf.gnuversions import GNUVerNeedSection

from cosim.master import native
from cosim.toolchain import prebuilt, shim

ROOT = Path(__file__).resolve().parent.parent
MACHINES = {"x86_64": "EM_X86_64", "aarch64": "EM_AARCH64"}


def packaged(suffix: str = ".so") -> list[Path]:
    return sorted([*shim.PREBUILT.glob(f"*/*{suffix}"), *native.LIBRARY_FOLDER.glob(f"*/*{suffix}")])


def glibc_needs(path: Path) -> set[tuple[int, int]]:
    """The GLIBC_x.y versions ``path`` needs, read from its version-needs section."""
    with open(path, "rb") as f:
        elf = ELFFile(f)
        needs = set()
        for section in elf.iter_sections():
            if isinstance(section, GNUVerNeedSection):
                for _, auxiliaries in section.iter_versions():
                    for aux in auxiliaries:
                        m = re.fullmatch(r"GLIBC_(\d+)\.(\d+)(?:\.\d+)?", aux.name)
                        if m:
                            needs.add((int(m.group(1)), int(m.group(2))))
        return needs


def test_the_package_holds_every_library_for_every_target():
    expected = {f"{t.name}/{name}" for t in shim.TARGETS.values() for name in (t.front_file(2), t.front_file(3), t.slave_file)}
    assert {p.relative_to(shim.PREBUILT).as_posix() for p in shim.PREBUILT.glob("*/*") if p.suffix in (".so", ".dll")} == expected
    assert {p.relative_to(native.LIBRARY_FOLDER).as_posix() for p in native.LIBRARY_FOLDER.glob("*/*")} == {
        f"{t.name}/loop{t.suffix}" for t in shim.TARGETS.values()}
    assert set(shim.TARGETS) == {"x86_64-linux", "aarch64-linux", "x86_64-windows"}


def pe_imports(data: bytes) -> tuple[int, int, set[str]]:
    """(machine, characteristics, the DLLs imported) of a PE file, read from its headers and its
    import directory."""
    import struct

    offset = struct.unpack_from("<I", data, 0x3C)[0]
    assert data[:2] == b"MZ" and data[offset:offset + 4] == b"PE\0\0"
    machine, sections, _, _, _, optional_size, characteristics = struct.unpack_from("<HHIIIHH", data, offset + 4)
    optional = offset + 24
    import_rva = struct.unpack_from("<I", data, optional + 112 + 8)[0]  # PE32+: data directory 1, the import table
    table = [struct.unpack_from("<IIII", data, optional + optional_size + 40 * i + 8) for i in range(sections)]

    def at(rva):  # a virtual address's place in the file
        return next(raw + rva - virtual for size, virtual, raw_size, raw in table if virtual <= rva < virtual + max(size, raw_size))

    names, entry = set(), at(import_rva)
    while True:
        name_rva = struct.unpack_from("<IIIII", data, entry)[3]
        if name_rva == 0:
            return machine, characteristics, names
        start = at(name_rva)
        names.add(data[start:data.index(b"\0", start)].decode().lower())
        entry += 20


@pytest.mark.parametrize("path", packaged(".dll"), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_each_windows_library_is_a_x86_64_dll_and_the_slave_one_imports_the_stable_abi_alone_of_python(path):
    machine, characteristics, imports = pe_imports(path.read_bytes())
    assert machine == 0x8664 and characteristics & 0x2000  # IMAGE_FILE_MACHINE_AMD64, IMAGE_FILE_DLL
    pythons = {n for n in imports if n.startswith("python")}
    assert pythons == ({"python3.dll"} if path.name == shim.WINDOWS.slave_file else set()), imports
    assert "kernel32.dll" in imports and not any(n.startswith(("msvcr", "libgcc", "libwinpthread")) for n in imports), imports


@pytest.mark.parametrize("path", packaged(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_each_linux_library_is_an_elf_of_its_architecture_needing_at_most_glibc_2_17(path):
    arch = path.parent.name.removesuffix("-linux")
    with open(path, "rb") as f:
        assert ELFFile(f).header["e_machine"] == MACHINES[arch]
    needs = glibc_needs(path)
    assert needs and max(needs) <= (2, 17), sorted(needs)


def test_the_slave_library_leaves_the_python_c_api_to_the_process_and_links_no_libpython():
    for arch in shim.ARCHITECTURES:
        with open(shim.PREBUILT / f"{arch}-linux" / shim.linux(arch).slave_file, "rb") as f:
            elf = ELFFile(f)
            dynamic = elf.get_section_by_name(".dynamic")
            needed = {tag.needed for tag in dynamic.iter_tags() if tag.entry.d_tag == "DT_NEEDED"}
            undefined = {s.name for s in elf.get_section_by_name(".dynsym").iter_symbols() if s["st_shndx"] == "SHN_UNDEF"}
        assert not any("python" in n for n in needed), needed
        assert {"PyObject_CallMethodObjArgs", "Py_DecRef", "PyGILState_Ensure", "_Py_NoneStruct"} <= undefined


def test_the_zig_pin_is_one_version_in_the_build_step_and_the_test_dependencies():
    pins = re.findall(r'"ziglang==([^"]+)"', (ROOT / "pyproject.toml").read_text())
    assert pins == [prebuilt.ZIG_VERSION]


@pytest.mark.slow
def test_the_package_libraries_are_the_build_of_todays_sources_with_the_pinned_zig_byte_for_byte():
    assert prebuilt.differences() == []


@pytest.mark.slow
def test_a_changed_source_is_seen_as_a_difference(tmp_path, monkeypatch):
    """The check can fail: a library built from another source differs from the package's."""
    loop, csv = prebuilt.LOOP_SOURCES
    changed = tmp_path / "loop.c"
    changed.write_text(loop.read_text().replace("#include <time.h>", "#include <time.h>\nint cosim_changed = 1;"))
    monkeypatch.setattr(prebuilt, "LIBRARIES", tuple(
        lib if lib.sources != prebuilt.LOOP_SOURCES else prebuilt.Library(lib.path, (changed, csv), lib.links, lib.std)
        for lib in prebuilt.LIBRARIES))
    monkeypatch.setattr(prebuilt, "LOOP_SOURCES", (changed, csv))
    assert prebuilt.differences(("x86_64-linux",)) == [f"{native.LIBRARY_FOLDER / 'x86_64-linux' / 'loop.so'} differs from the build of today's sources"]


@pytest.mark.slow  # builds the self-contained FMUs (a CPython copied into each)
def test_an_fmu_carries_the_packaged_libraries_as_they_are_and_the_builds_facts_beside_them(fmus, fmus3, self_contained_fmus):
    import sys

    for fmu, version in ((fmus["TwoLinkArm"], 2), (fmus3["TwoLinkArm"], 3)):
        targets = [shim.linux(shim.MACHINE), shim.WINDOWS] if version == 2 else list(shim.TARGETS.values())
        with zipfile.ZipFile(fmu) as z:
            assert {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/")} == {t.folder(version) for t in targets}
            for target in targets:
                folder = f"binaries/{target.folder(version)}/TwoLinkArm"
                assert z.read(folder + target.suffix) == (shim.PREBUILT / target.name / target.front_file(version)).read_bytes()
                assert z.read(folder + ".python" + target.suffix) == (shim.PREBUILT / target.name / target.slave_file).read_bytes()
                config = z.read(folder + ".python.cfg").decode()
                library = shim.libpython() if target.system == "linux" else ""
                assert f"self_contained=0\npython_minor={sys.version_info.minor}\npython_library={library or ''}\n" in config
    with zipfile.ZipFile(self_contained_fmus["TwoLinkArm"]) as z:
        config = z.read("binaries/linux64/TwoLinkArm.python.cfg").decode()
        carried = z.read(f"binaries/linux64/{shim.bundled_library()}")
    assert f"self_contained=1\npython_minor={sys.version_info.minor}\npython_library={shim.bundled_library()}\n" in config
    floor = re.search(r"glibc_floor=(\d+)\.(\d+)", config)
    assert floor and (int(floor[1]), int(floor[2])) >= max(glibc_needs_of_bytes(carried))


def glibc_needs_of_bytes(data: bytes) -> set[tuple[int, int]]:
    import tempfile

    with tempfile.NamedTemporaryFile(suffix=".so") as f:
        f.write(data)
        f.flush()
        return glibc_needs(Path(f.name))


def test_fmi2_fmus_for_aarch64_hold_its_libraries_in_linux64(tmp_path):
    from cosim.toolchain.build import build_all

    (fmu,) = build_all(tmp_path, names=("TwoLinkArm",), arch="aarch64")
    with zipfile.ZipFile(fmu) as z:
        assert z.read("binaries/linux64/TwoLinkArm.so") == (shim.PREBUILT / "aarch64-linux" / "front2.so").read_bytes()
        assert not [n for n in z.namelist() if n.startswith("binaries/") and not n.startswith(("binaries/linux64/", "binaries/win64/"))]


@pytest.mark.slow  # builds the self-contained FMUs (a CPython copied into each)
def test_self_contained_fmus_say_they_need_no_execution_tool_and_carry_nothing_that_needs_an_installed_python(
        fmus, fmus3, self_contained_fmus, self_contained_fmus3):
    from fmpy import read_model_description

    for chosen, needs in ((fmus, True), (fmus3, True), (self_contained_fmus, False), (self_contained_fmus3, False)):
        for name, fmu in chosen.items():
            assert read_model_description(str(fmu)).coSimulation.needsExecutionTool is needs, name
            names = zipfile.ZipFile(fmu).namelist()
            windows = shim.WINDOWS.folder(2 if chosen in (fmus, self_contained_fmus) else 3)
            assert f"binaries/{windows}/{name}.dll" in names, name  # ours, not pythonfmu's
            assert any(n.startswith(f"binaries/{windows}/python/") for n in names) is not needs, name


def test_the_architecture_and_the_kind_are_checked_with_the_rule(tmp_path):
    from cosim.master.errors import UsageError
    from cosim.toolchain.build import build_all

    with pytest.raises(UsageError, match=r"architecture 'riscv64' violates the rule: must be one of x86_64, aarch64"):
        build_all(tmp_path, names=("TwoLinkArm",), arch="riscv64")
    other = "aarch64" if shim.MACHINE == "x86_64" else "x86_64"
    with pytest.raises(UsageError, match=rf"architecture '{other}' violates the rule: a self-contained FMU carries this machine's Python"
                                         rf".*, unless --target-python names the CPython of the {other} machine it carries"):
        build_all(tmp_path, names=("TwoLinkArm",), arch=other, self_contained=True)
