"""`cosim replay`: pictures of the arm from a recorded run (MuJoCo's offscreen renderer)."""
