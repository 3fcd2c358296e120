"""FMUs are extracted once per content into the per-user cache (cosim/master/unpacked.py): found
again while unchanged, extracted anew when changed, never half-written, bounded in number, and a
temporary folder where the cache cannot be written or a second instance of one FMU is live."""
import os
import zipfile
from pathlib import Path

import pytest
from archives import damaged_copy, refusing_unlink
from fmi_helpers import edited_fmu

from cosim.master import archive, unpacked
from cosim.master.component import Component
from cosim.master.errors import ConfigurationError


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache" / "apidsm-cosim" / "unpacked"


@pytest.fixture
def extractions(monkeypatch):
    """Counts the archives actually extracted."""
    count = []
    real = archive.extract_archive

    def counted(*args, **kwargs):
        count.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(unpacked, "extract_archive", counted)
    monkeypatch.setattr("cosim.master.component.extract_archive", counted)
    return count


def loaded(path, instance="g"):
    comp = Component(instance, path)
    comp.instantiate(0.0, 1.0)
    comp.call("exitInitializationMode")
    comp.call("doStep", 0.0, 0.1, True)
    return comp


@pytest.fixture
def unread(toy_fmus, cache):
    """(component, folder) of Gain's cached extraction, without the kept reading of its description."""
    comp = loaded(toy_fmus["Gain"])
    comp.free()
    folder = Path(comp.unzip_dir)
    for kept in folder.glob(".modelDescription.*"):
        kept.unlink()
    return comp, folder


def test_an_unchanged_fmu_is_extracted_once_and_found_again(toy_fmus, cache, extractions):
    first = loaded(toy_fmus["Gain"])
    folder = Path(first.unzip_dir)
    first.free()
    again = loaded(toy_fmus["Gain"])
    again.free()
    assert Path(again.unzip_dir) == folder and folder.parent == cache and (folder / unpacked.MARKER).is_file()
    assert extractions == [str(toy_fmus["Gain"])]
    assert (folder / "modelDescription.xml").is_file() and not (folder / "documentation").exists()


def test_a_changed_fmu_gets_a_folder_of_its_own(toy_fmus, cache, tmp_path):
    changed = edited_fmu(toy_fmus["Gain"], tmp_path / "Gain.fmu", lambda xml: xml.replace(b'description="', b'description="x ', 1))
    a, b = loaded(toy_fmus["Gain"]), loaded(changed, "h")
    a.free(), b.free()
    assert a.unzip_dir != b.unzip_dir and sorted(p.name for p in cache.iterdir() if not p.name.startswith(".")) == \
        sorted([Path(a.unzip_dir).name, Path(b.unzip_dir).name])
    assert b"x " in (Path(b.unzip_dir) / "modelDescription.xml").read_bytes()


def test_two_live_instances_of_one_fmu_do_not_share_a_folder(toy_fmus, cache):
    """Each gets its own copy of the library, as before the cache: an FMU that keeps state per
    process (or may be instantiated only once per process) keeps working."""
    a, b = loaded(toy_fmus["Gain"], "a"), loaded(toy_fmus["Gain"], "b")
    try:
        assert a.unzip_dir != b.unzip_dir and Path(a.unzip_dir).parent == cache
        assert Path(b.unzip_dir).name.startswith("cosim-fmu-")
    finally:
        a.free(), b.free()
    assert Path(a.unzip_dir).is_dir() and not Path(b.unzip_dir).exists()
    c = loaded(toy_fmus["Gain"], "c")  # the cached folder is free again
    c.free()
    assert c.unzip_dir == a.unzip_dir


def test_an_incomplete_folder_is_extracted_again(toy_fmus, cache, extractions):
    comp = loaded(toy_fmus["Gain"])
    comp.free()
    folder = Path(comp.unzip_dir)
    (folder / unpacked.MARKER).unlink()
    (folder / "modelDescription.xml").write_text("half")
    comp = loaded(toy_fmus["Gain"])
    comp.free()
    assert comp.unzip_dir == str(folder) and len(extractions) == 2
    assert (folder / "modelDescription.xml").read_bytes().startswith(b"<?xml")


def test_a_hostile_archive_is_refused_and_leaves_nothing_in_the_cache(toy_fmus, cache, tmp_path):
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(toy_fmus["Gain"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, src.read(item))
        dst.writestr("../escape.txt", "x")
    with pytest.raises(ConfigurationError, match=r"refused: entry '\.\./escape\.txt' leaves the extraction folder"):
        Component("x", bad)
    assert list(cache.iterdir()) == [] and not (cache.parent / "escape.txt").exists()


def test_without_a_writable_cache_the_fmu_goes_to_a_temporary_folder_removed_after_use(toy_fmus, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    comp = loaded(toy_fmus["Gain"])
    assert Path(comp.unzip_dir).name.startswith("cosim-fmu-")
    comp.free()
    assert not Path(comp.unzip_dir).exists()


def test_only_the_most_recently_used_extractions_are_kept(toy_fmus, cache, tmp_path, monkeypatch):
    monkeypatch.setattr(unpacked, "KEEP", 2)
    folders = []
    for k in range(3):
        fmu = edited_fmu(toy_fmus["Gain"], tmp_path / f"G{k}.fmu", lambda xml, k=k: xml.replace(b'description="', f'description="{k} '.encode(), 1))
        comp = loaded(fmu)
        comp.free()
        folders.append(Path(comp.unzip_dir))
        os.utime(folders[-1] / unpacked.MARKER, (1000.0 + k, 1000.0 + k))  # distinct, ordered use times
    loaded(toy_fmus["Gain"]).free()  # a fourth: the least recently used are gone
    kept = sorted(p.name for p in cache.iterdir())
    assert len(kept) == 2 and folders[2].name in kept and folders[0].name not in kept and folders[1].name not in kept


def test_fmpys_reading_of_the_model_description_is_kept_and_a_damaged_one_read_again(toy_fmus, cache, monkeypatch):
    import fmpy

    from cosim.master import unpacked as module

    reads = []
    real = fmpy.read_model_description
    monkeypatch.setattr(fmpy, "read_model_description", lambda *a, **k: reads.append(a) or real(*a, **k))
    first = loaded(toy_fmus["Gain"])
    first.free()
    kept = Path(first.unzip_dir) / f".modelDescription.fmpy-{fmpy.__version__}.pickle"
    assert kept.is_file() and len(reads) == 1
    again = loaded(toy_fmus["Gain"])
    again.free()
    assert len(reads) == 1 and again.md.guid == first.md.guid
    assert [v.name for v in again.md.modelVariables] == [v.name for v in first.md.modelVariables]
    kept.write_bytes(b"not a pickle")
    third = module.model_description(first.unzip_dir)
    assert len(reads) == 2 and third.guid == first.md.guid and kept.read_bytes() != b"not a pickle"


def test_the_digest_is_blake2b_of_the_bytes():
    import hashlib

    from cosim.master.usercache import digest

    assert digest(b"abc").hexdigest() == hashlib.blake2b(b"abc", digest_size=16).hexdigest()
    h = digest()
    h.update(b"abc")
    assert h.hexdigest() == digest(b"abc").hexdigest() != digest(b"abd").hexdigest()


def test_our_fmu_is_extracted_without_what_this_platform_does_not_use(fmus, cache):
    comp = Component("plant", fmus["TwoLinkArm"])
    comp.free()
    folder = Path(comp.unzip_dir)
    with zipfile.ZipFile(fmus["TwoLinkArm"]) as z:
        names = z.namelist()
    assert any(n.startswith("documentation/") for n in names) and any(n.startswith("binaries/win64/") for n in names)
    assert (folder / "modelDescription.xml").is_file() and (folder / "resources").is_dir() and (folder / "binaries" / "linux64").is_dir()
    assert not (folder / "documentation").exists() and not (folder / "binaries" / "win64").exists()


def test_an_fmu_without_a_model_description_or_with_a_dtd_is_refused_by_name(toy_fmus, cache, tmp_path):
    bare = tmp_path / "bare.fmu"
    with zipfile.ZipFile(toy_fmus["Gain"]) as src, zipfile.ZipFile(bare, "w") as dst:
        for item in src.infolist():
            if item.filename != "modelDescription.xml":
                dst.writestr(item, src.read(item))
    with pytest.raises(ConfigurationError, match=r"refused: it holds no modelDescription\.xml"):
        Component("x", bare)
    with pytest.raises(archive.UsageError, match=r"refused: it holds no modelDescription\.xml"):  # unpack's own refusal
        unpacked.unpack(bare, "all", None, "modelDescription.xml")
    dtd = edited_fmu(toy_fmus["Gain"], tmp_path / "dtd.fmu",
                     lambda xml: xml.replace(b"<fmiModelDescription", b'<!DOCTYPE x [<!ENTITY e "e">]>\n<fmiModelDescription', 1))
    with pytest.raises(ConfigurationError) as info:
        Component("y", dtd)
    assert f"instance 'y': '{dtd}': modelDescription.xml: refused: the XML declares a DTD or entities" in str(info.value)
    assert [p.name for p in cache.iterdir()] == []  # neither is kept


def test_a_kept_reading_that_cannot_be_written_leaves_no_partial_file(unread, monkeypatch):
    import pickle

    comp, folder = unread

    def failing(*args, **kwargs):
        raise pickle.PicklingError("no")

    monkeypatch.setattr(pickle, "dump", failing)
    md = unpacked.model_description(folder)
    assert md.guid == comp.md.guid
    assert not list(folder.glob(".partial-*")) and not list(folder.glob(".modelDescription.*"))


def test_pruning_removes_old_partial_folders_and_ignores_incomplete_ones(toy_fmus, cache, monkeypatch):
    import time

    monkeypatch.setattr(unpacked, "KEEP", 1)
    cache.mkdir(parents=True)
    old, new, stray = cache / ".partial-old", cache / ".partial-new", cache / "no-marker"
    for folder in (old, new, stray):
        folder.mkdir()
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    loaded(toy_fmus["Gain"]).free()
    names = {p.name for p in cache.iterdir()}
    assert ".partial-old" not in names and {".partial-new", "no-marker"} <= names  # a partial one may still be written
    assert len([n for n in names if not n.startswith(".") and n != "no-marker"]) == 1


@pytest.mark.parametrize("user, folder", [("unpacked", "unpacked"), ("fmus", "")])
def test_every_cache_is_under_xdg_cache_home_or_the_home_folders_cache(user, folder, tmp_path, monkeypatch):
    """The extracted FMUs and the command line's FMUs: one rule for where they go (the FMUs'
    bytecode cache follows it too: tests/test_chroots.py)."""
    from cosim.toolchain import cache

    where = {"unpacked": unpacked.cache_root, "fmus": cache.cache_root}[user]
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert where() == tmp_path / "x" / "apidsm-cosim" / folder
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert where() == tmp_path / "home" / ".cache" / "apidsm-cosim" / folder


def test_the_folder_is_named_by_the_rule_version_the_extraction_rule_and_the_archives_bytes(tmp_path):
    """The key of a cached extraction: BLAKE2b-128 of the rule's version, the extraction rule and
    the archive's bytes, each field ended by a NUL (so that no rule and bytes run into another)."""
    import hashlib

    path = tmp_path / "x.fmu"
    path.write_bytes(b"PK archive bytes")
    expected = hashlib.blake2b(b"1\0linux64\0PK archive bytes", digest_size=16).hexdigest()
    assert unpacked._digest(path, "linux64") == expected
    assert unpacked._digest(path, "linux6") != expected


def test_the_kept_reading_is_written_beside_it_under_a_partial_name_then_renamed(unread, monkeypatch):
    """Written in the folder itself (a rename there is atomic) under a name the cache's own
    pruning knows as partial, so that a reader never meets half of one."""
    _, folder = unread
    renamed = []
    real = os.replace
    monkeypatch.setattr(os, "replace", lambda src, dst: renamed.append((Path(src), Path(dst))) or real(src, dst))
    unpacked.model_description(folder)
    [(src, dst)] = renamed
    assert src.parent == dst.parent == folder and src.name.startswith(".partial-") and dst.name.startswith(".modelDescription.fmpy-")


def test_a_folder_this_process_cannot_write_still_gives_the_reading(unread, monkeypatch):
    import tempfile

    comp, folder = unread

    def refusing(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", refusing)
    assert unpacked.model_description(folder).guid == comp.md.guid
    assert not list(folder.glob(".modelDescription.*"))


def test_a_partial_folder_over_an_hour_old_is_removed_and_one_younger_kept(toy_fmus, cache):
    import time

    cache.mkdir(parents=True)
    older, younger = cache / ".partial-older", cache / ".partial-younger"
    for folder, age in ((older, 3600.5), (younger, 3599.0)):
        folder.mkdir()
        os.utime(folder, (time.time() - age, time.time() - age))
    loaded(toy_fmus["Gain"]).free()
    names = {p.name for p in cache.iterdir()}
    assert ".partial-older" not in names and ".partial-younger" in names


def test_pruning_goes_on_past_what_will_not_be_removed(toy_fmus, cache, monkeypatch):
    """A partial folder and an extraction beyond KEEP that cannot be removed (a file in use, say)
    stay where they are; the load that pruned goes on."""
    import time

    monkeypatch.setattr(unpacked, "KEEP", 1)
    cache.mkdir(parents=True)
    stale, extra = cache / ".partial-stale", cache / ("0" * 32)
    for folder in (stale, extra):
        folder.mkdir()
        (folder / "stuck").write_bytes(b"x")
    (extra / unpacked.MARKER).write_bytes(b"")
    os.utime(stale, (time.time() - 7200, time.time() - 7200))
    os.utime(extra / unpacked.MARKER, (time.time() - 7200, time.time() - 7200))
    refusing_unlink(monkeypatch, "stuck")
    comp = loaded(toy_fmus["Gain"])
    comp.free()
    assert (stale / "stuck").exists() and (extra / "stuck").exists() and Path(comp.unzip_dir).parent == cache


def test_the_extraction_is_made_in_the_cache_under_a_partial_name(toy_fmus, cache, monkeypatch):
    """In the cache's own folder (the rename into place is atomic) under the name pruning knows as
    partial (a process that dies half-way leaves one that goes an hour later)."""
    targets = []
    real = unpacked.extract_archive
    monkeypatch.setattr(unpacked, "extract_archive", lambda path, target, **kw: targets.append(Path(target)) or real(path, target, **kw))
    loaded(toy_fmus["Gain"]).free()
    [target] = targets
    assert target.parent == cache and target.name.startswith(".partial-") and not target.exists()


def test_a_damaged_fmu_whose_partial_extraction_will_not_go_away_is_still_named_as_damaged(toy_fmus, cache, tmp_path, monkeypatch):
    with zipfile.ZipFile(toy_fmus["Gain"]) as z:
        last = max(z.infolist(), key=lambda i: i.header_offset).filename
    path = damaged_copy(toy_fmus["Gain"], tmp_path / "damaged.fmu", last, "crc")
    refusing_unlink(monkeypatch)
    with pytest.raises(ConfigurationError, match=f"entry '{last}' is damaged"):
        unpacked.unpack(path, "all", None, "modelDescription.xml")
    monkeypatch.undo()
    assert [p.name[:9] for p in cache.iterdir()] == [".partial-"]  # left for pruning


def test_a_kept_reading_whose_partial_file_will_not_go_away_still_gives_the_reading(unread, monkeypatch):
    import pickle

    comp, folder = unread

    def failing(*args, **kwargs):
        raise pickle.PicklingError("no")

    monkeypatch.setattr(pickle, "dump", failing)
    refusing_unlink(monkeypatch)
    assert unpacked.model_description(folder).guid == comp.md.guid
    monkeypatch.undo()
    assert len(list(folder.glob(".partial-*"))) == 1 and not list(folder.glob(".modelDescription.*"))
