"""Ultrasonic thickness gauge FMU (build/fmus/gauge.fmu); see README.md."""
