"""Files: netCDF records, bond-parameter files, TOML text and VTK snapshots."""
