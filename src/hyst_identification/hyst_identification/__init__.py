"""Identification of the bench plants from recorded bags: data sets and model fitting."""
