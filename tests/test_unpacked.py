"""FMUs are extracted once per content into the per-user cache (cosim/master/unpacked.py): found
again while unchanged, extracted anew when changed, never half-written, bounded in number, and a
temporary folder where the cache cannot be written or a second instance of one FMU is live."""
import os
import zipfile
from pathlib import Path

import pytest

from cosim.master import archive, unpacked
from cosim.master.component import Component
from cosim.master.errors import ConfigurationError
from fmi_helpers import edited_fmu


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
