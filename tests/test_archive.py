"""cosim/master/archive.py on its own, in this process: every refusal names the file and the
entry in its own words, the limits hold to the byte, what extraction writes is what the archive
holds, and a folder that will not go away does not stop a run."""
import shutil
import zipfile
from pathlib import Path

import pytest
from archives import damaged_copy, refusing_unlink, zipped

from cosim.master import archive
from cosim.master.errors import ConfigurationError, UsageError

DESCRIPTION = b'<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="2.0"/>\n'


@pytest.mark.parametrize("entry, reason", [
    ("/etc/x", "is an absolute path"), ("\\x", "is an absolute path"), ("C:", "is an absolute path"), ("C:x", "is an absolute path"),
    ("a/../../x", "leaves the extraction folder (..)"), ("a\\..\\x", "leaves the extraction folder (..)"),
])
def test_each_unsafe_entry_is_refused_naming_the_archive_the_entry_and_why(tmp_path, entry, reason):
    path = zipped(tmp_path / "bad.fmu", {"modelDescription.xml": DESCRIPTION, entry: b"x"})
    with pytest.raises(UsageError) as info:
        archive.check_archive(path)
    assert str(info.value) == f"{str(path)!r}: refused: entry {entry!r} {reason}"


def test_names_that_only_look_unsafe_are_taken(tmp_path):
    """A one-letter name, a colon past the second character, dots inside a name."""
    entries = {"C": b"1", "ab:c": b"2", "a..b/..c": b"3", "modelDescription.xml": DESCRIPTION}
    path = zipped(tmp_path / "fine.fmu", entries)
    assert [i.filename for i in archive.check_archive(path)] == list(entries)


def test_a_symbolic_link_and_an_archive_without_the_required_entry_are_refused_by_name(tmp_path):
    link = zipped(tmp_path / "link.fmu", {"modelDescription.xml": DESCRIPTION}, symlinks=[("resources/up", "..")])
    with pytest.raises(UsageError) as info:
        archive.check_archive(link)
    assert str(info.value) == f"{str(link)!r}: refused: entry 'resources/up' is a symbolic link"
    bare = zipped(tmp_path / "bare.fmu", {"resources/x": b"x"})
    assert archive.check_archive(bare)  # nothing is required unless asked
    with pytest.raises(UsageError) as info:
        archive.check_archive(bare, "modelDescription.xml")
    assert str(info.value) == f"{str(bare)!r}: refused: it holds no modelDescription.xml"


def test_the_inflation_limit_holds_to_the_byte(tmp_path, monkeypatch):
    path = zipped(tmp_path / "big.fmu", {"a": b"x" * 600, "b": b"y" * 400})
    monkeypatch.setattr(archive, "MAX_INFLATED", 1000)
    assert len(archive.check_archive(path)) == 2
    monkeypatch.setattr(archive, "MAX_INFLATED", 999)
    with pytest.raises(UsageError) as info:
        archive.check_archive(path)
    assert str(info.value) == f"{str(path)!r}: refused: it would inflate to 1000 bytes (limit 999)"


def test_not_a_zip_and_an_unreadable_zip_are_refused_naming_the_file(tmp_path):
    text = tmp_path / "text.fmu"
    text.write_text("not a zip")
    with pytest.raises(UsageError) as info:
        archive.check_archive(text)
    assert str(info.value) == f"{str(text)!r}: not a zip archive"
    good = zipped(tmp_path / "good.fmu", {"modelDescription.xml": DESCRIPTION})
    cut = tmp_path / "cut.fmu"  # the end record is there, the directory it points to is not
    data = good.read_bytes()
    end = data.rindex(b"PK\x05\x06")
    cut.write_bytes(data[:end - 10] + data[end:])
    assert zipfile.is_zipfile(cut)
    with pytest.raises(UsageError) as info:
        archive.check_archive(cut)
    assert str(info.value).startswith(f"{str(cut)!r}: unreadable zip archive: ")


def test_extraction_writes_the_entries_kept_and_the_empty_folders_and_nothing_else(tmp_path):
    path = zipped(tmp_path / "x.fmu", {"modelDescription.xml": DESCRIPTION, "resources/a/b.txt": b"b", "documentation/d.html": b"d"},
                  folders=["resources/empty/"])
    target = tmp_path / "out"
    target.mkdir()
    archive.extract_archive(path, target, "modelDescription.xml", keep=lambda name: not name.startswith("documentation/"))
    written = sorted(p.relative_to(target).as_posix() + ("/" if p.is_dir() else "") for p in target.rglob("*"))
    assert written == ["modelDescription.xml", "resources/", "resources/a/", "resources/a/b.txt", "resources/empty/"]
    assert (target / "resources/a/b.txt").read_bytes() == b"b"


def test_an_entry_that_a_link_already_in_the_target_would_lead_out_is_refused(tmp_path):
    """The checks see only the archive; extraction also refuses a destination that resolves
    outside the target (a link in the folder itself)."""
    outside = tmp_path / "outside"
    outside.mkdir()
    target = tmp_path / "out"
    target.mkdir()
    (target / "resources").symlink_to(outside)
    path = zipped(tmp_path / "x.fmu", {"modelDescription.xml": DESCRIPTION, "resources/x.txt": b"x"})
    with pytest.raises(UsageError) as info:
        archive.extract_archive(path, target)
    assert str(info.value) == f"{str(path)!r}: refused: entry 'resources/x.txt' leaves the extraction folder"
    assert list(outside.iterdir()) == []


@pytest.mark.parametrize("how", ["deflate", "crc"])
def test_a_damaged_entry_is_named_with_the_archive_and_what_zip_said(tmp_path, how):
    path = damaged_copy(zipped(tmp_path / "x.fmu", {"modelDescription.xml": DESCRIPTION * 50, "resources/r.txt": bytes(range(256)) * 40}),
                        tmp_path / "damaged.fmu", "resources/r.txt", how)
    target = tmp_path / "out"
    target.mkdir()
    with pytest.raises(ConfigurationError) as info:
        archive.extract_archive(path, target)
    with zipfile.ZipFile(path) as z, pytest.raises(archive.damage_kinds()) as read:  # what zipfile itself says of the entry
        z.read("resources/r.txt")
    assert str(info.value) == f"{str(path)!r}: entry 'resources/r.txt' is damaged ({read.value}); the file is corrupt: download or copy it again"


def test_fmpys_reading_of_a_damaged_or_foreign_archive_is_one_line_naming_it(tmp_path):
    path = damaged_copy(zipped(tmp_path / "x.fmu", {"modelDescription.xml": DESCRIPTION * 50}), tmp_path / "damaged.fmu",
                        "modelDescription.xml", "crc")
    with pytest.raises(ConfigurationError) as info:
        archive.read_fmu_description(path)
    said = str(info.value)
    assert said.startswith(f"{str(path)!r}: entry 'modelDescription.xml' is damaged (Bad CRC-32") and "\n" not in said
    foreign = zipped(tmp_path / "foreign.fmu", {"modelDescription.xml": b"<notAnFmu/>"})
    with pytest.raises(ConfigurationError) as info:
        archive.read_fmu_description(foreign)
    assert str(info.value).startswith(f"cannot read the FMU {str(foreign)!r}: ") and len(str(info.value)) > len(f"cannot read the FMU {str(foreign)!r}: ")


def test_xml_errors_name_the_file_as_the_user_knows_it(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<a>")
    with pytest.raises(UsageError) as info:
        archive.parse_xml(bad)
    assert str(info.value).startswith(f"{str(bad)!r}: not well-formed XML: ")
    with pytest.raises(UsageError) as info:
        archive.parse_xml(bad, shown="'x.ssp': SystemStructure.ssd")
    assert str(info.value).startswith("'x.ssp': SystemStructure.ssd: not well-formed XML: ")
    dtd = tmp_path / "dtd.xml"
    dtd.write_text('<?xml version="1.0"?>\n<!DOCTYPE a>\n<a/>\n')
    with pytest.raises(UsageError) as info:
        archive.parse_xml(dtd)
    assert str(info.value) == f"{str(dtd)!r}: refused: the XML declares a DTD or entities (DTDForbidden)"


def test_a_temporary_folder_that_will_not_go_away_is_left_and_forgotten_without_an_error(tmp_path, monkeypatch):
    path = archive.temporary_folder("cosim-test-")
    (Path(path) / "stuck").write_bytes(b"x")
    refusing_unlink(monkeypatch, "stuck")
    archive.remove_temporary(path)  # no error: a run's end is not the place to fail
    assert path not in archive._LIVE and (Path(path) / "stuck").exists()
    monkeypatch.undo()
    shutil.rmtree(path)
