"""Background work: the job runner and the jobs the panels start (export, measure, rig solve)."""
