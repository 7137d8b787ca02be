"""The two stepping loops over one schedule (cosim/schedule.py), which make the same FMU calls
in the same order (tested bit-identical):

- python_loop.py: the loop in Python, the reference and the fallback;
- c_loop.c: the loop in C, built at first use by c_loop.py (which lays a run's schedule out
  for it) with the plan's structs declared once in c_loop_layout.py;
- stepper.py: what either is to the master (Stepper) and how one fails (StepFailed).
"""
