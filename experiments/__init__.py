"""The paper's experiments: campaign (grid, runner, store), tables, plots, peers."""
