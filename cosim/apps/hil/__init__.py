"""The hardware-in-the-loop bench (``cosim hil run``): a scenario whose plant is a HIL FMU, run
against the emulator (started here) or a real DCP slave, with a timing report."""
