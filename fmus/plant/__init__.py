"""The underwater manipulator plant: MJCF (manipulator.xml), its Python view (model.py) and the
MuJoCo-linked C FMU (plant.c, built by build.py into build/fmus/plant.fmu)."""
