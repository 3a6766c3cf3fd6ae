"""Result generators: rerun an experiment family and write its document under docs/results."""
