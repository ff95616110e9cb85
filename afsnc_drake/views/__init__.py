"""What people look at: the paper's figures (matplotlib) and the arm in Meshcat.

Imports the loop and everything below it.
"""
