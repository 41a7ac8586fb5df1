"""Command-line options shared by the commands and the scenario scripts."""
