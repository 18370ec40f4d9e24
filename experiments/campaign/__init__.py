"""`auv-campaign`: seeded Monte Carlo and sweeps of `auv-experiment` runs.

- :mod:`experiments.campaign.spec`: the YAML spec, validated, and its runs (each an
  ``auv-experiment`` argument list with a stable key and its own seed);
- :mod:`experiments.campaign.engine`: flying the runs on local processes or a Dask cluster,
  retrying a run whose worker died, recording a run that raised as failed;
- :mod:`experiments.campaign.store`: the Parquet part files and the manifest of a campaign
  directory (resume, refusal of a changed spec);
- :mod:`experiments.campaign.report`: Markdown and PNG statistics of a campaign;
- :mod:`experiments.campaign.cli`: ``auv-campaign run | rerun | report``.
"""
