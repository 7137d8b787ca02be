"""`cosim view`: pictures of the arm from a recorded run (MuJoCo's offscreen renderer)."""
