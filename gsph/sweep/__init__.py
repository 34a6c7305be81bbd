"""`gsph sweep`: run the combinations of a few case settings, measure each run's cost and its
error against a built-in reference, and write one table (sweep.nc, sweep.csv) with plots.

    spec        --vary parsing, the combinations, their validation (before any run)
    runner      one run (in this process or one per SLURM array task), the whole sweep, collect
    table       the table of the runs: CF NetCDF (dimension `run`) and CSV
    references  built-in references: run directory -> error metrics
    exact       analytic solutions the references use (Morris 1997 series, sloshing, Biesel)
    plots       error against cost, Pareto front
    report      docs/accuracy.md from sweep outputs
"""
