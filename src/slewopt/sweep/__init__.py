"""Sweeps beyond one process: grids over problem fields and Monte Carlo draws, run serially,
on a local process pool or on Dask, stored resumably as Parquet (see ``slewopt sweep``)."""
