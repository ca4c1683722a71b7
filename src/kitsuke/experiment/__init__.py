"""The paper's experiment (§4) as data: generated motions on a standard skeleton."""
