"""Test helpers shared by the test files, the documents' generators and the benchmarks:
independent implementations, bad inputs, the repository's scripts, browser and Meshcat
drivers, sweep fault hooks, scenarios."""
