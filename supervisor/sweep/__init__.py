"""Sweeps: a recipe's seeds as learning runs, on a process pool or Ray, and their report.

* :mod:`.recipe` - the recipe file (``deds learn`` options, seeds, criterion);
* :mod:`.run` - running the runs (skip complete, resume started, retry a crash once);
* :mod:`.report` - success fractions with Wilson intervals, learning speed by execution;
* :mod:`.plot` - every seed's evaluation curves with the median and quartiles.
"""
