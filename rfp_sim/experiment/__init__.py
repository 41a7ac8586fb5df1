"""One tracked run from options to outputs: inputs, simulation, table, files."""
