"""ost-bench: sweeps of scenes x controllers x seeds, stored one record per episode, reported.

``ost-bench run --out DIR`` plays a suite (:mod:`baselines.bench.suites`) or a grid through the
evaluation runner and stores each record (:mod:`baselines.bench.store`); ``ost-bench report DIR``
aggregates them (:mod:`baselines.bench.stats`) into Markdown, figures and the claims table.
"""
