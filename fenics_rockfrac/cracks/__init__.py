"""Cracks nucleated and grown during a run (MODEL.md §7).

The network, the mesh changes that follow it, the statistics and figures of the paper's
Figs. 7-9, and the run's crack checks.

``nucleation`` (vertex strengths and stresses, critical planes), ``adapt`` (vertex moves with
a conservative transfer), ``network`` (nucleation, growth, coalescence; serial, and under MPI
through rank 0's serial copy), ``stats`` (segment tables, summaries, figures), ``driver`` (the
checks between steps, and the outputs).
"""
