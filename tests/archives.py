"""Damaged archives made by the tests: a zip whose directory is intact but whose bytes are not."""
import zipfile


def damaged_copy(fmu, target, entry, how):
    """A copy of ``fmu`` with ``entry`` damaged: its deflated bytes flipped ("deflate"), or its
    CRC-32 changed in both headers ("crc"), the archive's directory otherwise intact."""
    data = bytearray(fmu.read_bytes())
    with zipfile.ZipFile(fmu) as z:
        info = z.getinfo(entry)
    local = info.header_offset
    start = local + 30 + int.from_bytes(data[local + 26:local + 28], "little") + int.from_bytes(data[local + 28:local + 30], "little")
    if how == "deflate":
        for i in range(start + 10, start + 40):
            data[i] ^= 0x55
    else:
        wrong = ((info.CRC ^ 0xFFFF) & 0xFFFFFFFF).to_bytes(4, "little")
        data[local + 14:local + 18] = wrong
        central = next(i for i in _central_records(data) if data[i + 46:i + 46 + len(entry)] == entry.encode())
        data[central + 16:central + 20] = wrong
    target.write_bytes(bytes(data))
    return target


def _central_records(data):
    i = data.find(b"PK\x01\x02")
    while i >= 0:
        yield i
        i = data.find(b"PK\x01\x02", i + 4)
