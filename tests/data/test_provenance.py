"""One provenance builder for identified models (CLI and demo)."""

import hashlib

from eme_cosim.data.provenance import file_record, file_sha256, identification_provenance


def test_digest_is_sha256_of_the_whole_file(tmp_path):
    path = tmp_path / "big.bin"
    data = bytes(range(256)) * 9000  # more than one 1 MiB block
    path.write_bytes(data)
    assert file_sha256(path) == hashlib.sha256(data).hexdigest()
    assert file_record(path) == {"file": str(path), "sha256": hashlib.sha256(data).hexdigest()}


def test_identification_provenance_records_every_file(tmp_path):
    files = []
    for k, name in enumerate(("steady.csv", "a.csv", "b.csv")):
        files.append(tmp_path / name)
        files[-1].write_text(f"x\n{k}\n")
    prov = identification_provenance("eme-cosim 9", files[0], files[1:],
                                     settings={"alpha": ["W_f", "A_n"]},
                                     names=lambda p: p.name)
    assert set(prov) == {"tool", "date", "steady", "dynamic", "settings"}
    assert prov["tool"] == "eme-cosim 9" and prov["settings"] == {"alpha": ["W_f", "A_n"]}
    assert prov["steady"] == {"file": "steady.csv", "sha256": file_sha256(files[0])}
    assert [r["file"] for r in prov["dynamic"]] == ["a.csv", "b.csv"]
    assert prov["dynamic"][1]["sha256"] == hashlib.sha256(b"x\n2\n").hexdigest()
    assert prov["date"].endswith("+00:00")
