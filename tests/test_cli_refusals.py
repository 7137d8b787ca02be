"""What the CLI refuses before any work, in one line and exit 2 (or 1 for an unusable FMU),
instead of failing later: a recording that cannot fit in memory, an FMU without a binary for
this platform, an archive too large to unpack, an SSP package with two components of one name,
and an export over a file that is not an SSP package or without --force."""

from __future__ import annotations

import zipfile
from pathlib import Path

from cosim.cli import main

from cosim_helpers import write_scenario

SCENARIO = """\
stop_time: {stop}
step: 0.001
components:
  plant: {{fmu: {plant}}}
  ctrl: {{fmu: pid, parameters: {{r: 0.1}}}}
connections:
  - plant.pos -> ctrl.y
  - ctrl.u -> plant.F
"""


def one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_a_recording_larger_than_memory_is_refused_by_validate(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    path = write_scenario(tmp_path, SCENARIO.format(stop="1.0e9", plant="msd_plant"))
    assert main(["validate", str(path)]) == 2
    err = one_error(capsys)
    assert ":1:12: the recording would take" in err and "GiB" in err and "stop_time" in err


def copy_without(fmu: Path, out: Path, drop_prefix: str) -> Path:
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            if not info.filename.startswith(drop_prefix):
                dst.writestr(info, src.read(info))
    return out


def test_an_fmu_without_a_binary_for_this_platform_is_named_by_validate(built_fmus, tmp_path,
                                                                        capsys):
    plant = copy_without(built_fmus["msd_plant"], tmp_path / "plant_nobin.fmu", "binaries/")
    built_fmus["pid"]
    path = write_scenario(tmp_path, SCENARIO.format(stop="0.01", plant=plant))
    assert main(["validate", str(path)]) == 2
    err = one_error(capsys)
    assert "no binary for this platform (binaries/linux64/" in err and "no binaries" in err


def test_an_fmu_that_unpacks_to_more_than_the_limit_is_refused(built_fmus, tmp_path, capsys,
                                                               monkeypatch):
    import cosim.fmu_instance as fi

    built_fmus["msd_plant"], built_fmus["pid"]
    size = sum(i.file_size for i in zipfile.ZipFile(built_fmus["msd_plant"]).infolist())
    monkeypatch.setattr(fi, "MAX_UNPACKED_BYTES", size - 1)
    monkeypatch.setattr(fi.ModelInfo, "_read", {})
    path = write_scenario(tmp_path, SCENARIO.format(stop="0.01", plant="msd_plant"))
    assert main(["validate", str(path)]) == 2
    assert "refusing to unpack it" in one_error(capsys)


def test_export_never_overwrites_a_file_that_is_not_a_package(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    path = write_scenario(tmp_path, SCENARIO.format(stop="0.01", plant="msd_plant"))
    notes = tmp_path / "notes.ssp"
    notes.write_text("my notes")
    assert main(["export", str(path), "--ssp", str(notes)]) == 2
    assert "is not an SSP package; refusing to overwrite it" in one_error(capsys)
    assert notes.read_text() == "my notes"
    pkg = tmp_path / "s.ssp"
    assert main(["export", str(path), "--ssp", str(pkg)]) == 0
    capsys.readouterr()
    assert main(["export", str(path), "--ssp", str(pkg)]) == 2
    assert "exists; give --force to overwrite it" in one_error(capsys)
    assert main(["export", str(path), "--ssp", str(pkg), "--force"]) == 0


def test_an_ssp_with_two_components_of_one_name_is_named(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    path = write_scenario(tmp_path, SCENARIO.format(stop="0.01", plant="msd_plant"))
    pkg = tmp_path / "s.ssp"
    assert main(["export", str(path), "--ssp", str(pkg)]) == 0
    with zipfile.ZipFile(pkg) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    ssd = members["SystemStructure.ssd"].decode()
    assert 'name="ctrl"' in ssd
    members["SystemStructure.ssd"] = ssd.replace('name="ctrl"', 'name="plant"', 1).encode()
    twin = tmp_path / "twin.ssp"
    with zipfile.ZipFile(twin, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    capsys.readouterr()
    assert main(["validate", str(twin)]) == 2
    err = capsys.readouterr().err
    assert "component name 'plant' is used twice" in err and "Traceback" not in err
