"""Write the collocated copies of the paper's contact scenarios (point_inspection, path_inspection,
thickness) into this folder: the same files with the joint servo closed on the motor-side
encoders, ``plant.q_motor -> pos.q`` and ``plant.qd_motor -> pos.qd`` (a harmonic-drive servo
as drives close it, the output-side encoders kept for the IK, the estimator and the pose
outputs), and the calibration file's path from here. Run it after changing a paper contact
scenario; tests/test_paper_collocated.py fails while they differ.

    python scenarios/paper/collocated/derive.py
"""

from pathlib import Path

HERE = Path(__file__).resolve().parent
PAPER = HERE.parent
NAMES = ("point_inspection", "path_inspection", "thickness")
#: output-side wiring of the paper scenario -> the collocated one
WIRING = {"  - plant.q -> pos.q\n": "  - plant.q_motor -> pos.q\n",
          "  - plant.qd -> pos.qd\n": "  - plant.qd_motor -> pos.qd\n"}


def header(name: str) -> str:
    return (f"name: {name}_collocated\n"
            "description: >\n"
            f"  The paper's {name} (scenarios/paper/{name}.yaml, written from it by\n"
            "  scenarios/paper/collocated/derive.py) with the joint servo closed on the motor-side\n"
            "  encoders (plant.q_motor, plant.qd_motor: collocated with the drives' torque, the\n"
            "  harmonic drives' springs outside the position loop); the IK, the F/T estimator and\n"
            "  the admittance keep the output-side encoders. Everything else is the paper file's.\n"
            "  What it does and why: docs/paper/contact.md, \"Collocated servo\".")


def derive(name: str, paper: str) -> str:
    body = paper[paper.index("\nstop_time"):]
    for old, new in WIRING.items():
        if body.count(old) != 1:
            raise ValueError(f"{name}.yaml: expected the connection {old.strip()!r} once")
        body = body.replace(old, new)
    body = body.replace("parameters_file: calibration/", "parameters_file: ../calibration/")
    return header(name) + body


if __name__ == "__main__":
    for name in NAMES:
        out = HERE / f"{name}.yaml"
        out.write_text(derive(name, (PAPER / f"{name}.yaml").read_text()))
        print(f"written: {out}")
