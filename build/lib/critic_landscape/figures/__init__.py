"""Every figure, static (matplotlib) and interactive (plotly). Figures read datasets only.

- :mod:`.style` (canvas, text fitting, saving) and :mod:`.labels` (names, titles, axis labels):
  shared by every figure;
- :mod:`.trajectories`: one episode's states and control (a run's recorded episode, the PD
  baseline); :mod:`.runs`: a run over training (steps per trial, critic loss, dJ/du);
- :mod:`.surfaces`: a landscape's 3-D surface and contour; :mod:`.evolution`: the evolution's
  frames and GIF;
- :mod:`.stats`, :mod:`.separation`: the across-seed figures, drawn from the statistics tables;
- :mod:`.interactive`: the plotly page of every representative landscape.
"""
