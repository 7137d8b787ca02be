"""Write scenarios/hil/point_inspection.yaml from the paper's point inspection: the same file
with hil_plant for plant (and the calibration file's path from here). Run it after changing
scenarios/paper/point_inspection.yaml; tests/test_hil_bench.py fails while the two differ.

    python scenarios/hil/derive.py
"""

from pathlib import Path

HERE = Path(__file__).resolve().parent
PAPER = HERE.parent / "paper" / "point_inspection.yaml"
HIL = HERE / "point_inspection.yaml"

HEADER = """name: hil_point_inspection
description: >
  Hardware in the loop: the paper's point inspection (scenarios/paper/point_inspection.yaml) with
  the plant behind a DCP 1.0 link, hil_plant in place of plant (the one line that differs, with
  the calibration file's path); run it with `cosim hil run scenarios/hil/point_inspection.yaml`,
  which serves plant.fmu with the emulator (or --endpoint HOST:PORT for a real slave).
  Everything else is scenarios/paper/point_inspection.yaml (written by scenarios/hil/derive.py)."""


def derive(paper: str) -> str:
    body = paper[paper.index("\nstop_time"):]
    body = body.replace("    fmu: plant\n", "    fmu: hil_plant\n", 1)
    body = body.replace("parameters_file: calibration/", "parameters_file: ../paper/calibration/")
    return HEADER + body


if __name__ == "__main__":
    HIL.write_text(derive(PAPER.read_text()))
    print(f"written: {HIL}")
