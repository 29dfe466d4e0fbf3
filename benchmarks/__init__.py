"""The project's measurements, by kind: ``timings/`` (side-by-side timings, ``bench_*.py``),
``studies/`` (seed studies that train and score runs), ``report/`` (the benchmark pages'
tables and sentences, made from the records alone), ``study/`` (the committed records); and
``runner.py``, the one way they all run ``reacher-train`` and read its records. Run a script
as a module from the repository root: ``python -m benchmarks.timings.bench_update``."""
