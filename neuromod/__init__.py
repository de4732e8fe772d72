"""The paper's model: coverage grid, SARSA(lambda), GRN neuromodulation, evolution."""

__version__ = "0.1.0"
