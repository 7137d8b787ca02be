"""Hardware-in-the-loop: the HIL slave FMU, its wire protocol and a hardware emulator."""
