"""Analysis of bench bags: metrics and plots per experiment type."""
