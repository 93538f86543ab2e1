"""Monte Carlo campaigns (``kanechain mc ...``, docs/monte-carlo.md).

A campaign disperses keys of one scenario file, integrates every run with the
compiled loop, and keeps every applied value on record so that any run can be
written back as a scenario file that ``kanechain run`` reproduces bit for bit.

Modules, one job each:

- ``keys``: a key as the scenario file spells it (``arm.body[2].k``) found
  in the parsed TOML document;
- ``distributions``: the random draws (scalars, vectors, attitudes, inertias);
- ``dispersions``: the dispersion file, read and checked against the scenario;
- ``draws``: run i's values from (seed, i), put into the scenario document;
- ``plan``: what a campaign is (scenario, dispersions, seed, runs, retention);
- ``worker``: one run, from its index to the arrays that are stored;
- ``figures_of_merit``: the final-state figures of one trajectory;
- ``store``: the campaign folder (Zarr arrays, summary.csv);
- ``executor``: a local process pool or a Dask cluster, streaming results;
- ``orphans``: a local worker ends when its driver dies;
- ``statistics`` and ``figures``: what ``mc summary`` prints and draws;
- ``commands``: the ``kanechain mc`` subcommands.
"""
