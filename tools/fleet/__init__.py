# SPDX-License-Identifier: MIT
"""fleet: replays of many machines' logs on Dask into a Parquet dataset."""
