"""Tools of rins: the ./rins command line, the orchestrator of a run, the MCAP recorder and
player, the batch engine and the reports.
"""
