"""The bridge between the physical robot and the paper's 10x10 grid agent."""
