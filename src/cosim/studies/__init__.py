"""Design studies: parameter sweeps run locally or on Dask."""
