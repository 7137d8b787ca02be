"""The HIL FMU: an FMI 2.0 Co-Simulation FMU that is the DCP 1.0 master of one slave."""
