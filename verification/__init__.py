"""Verification harness: SPH against independent references on resolution ladders.

``python -m verification list`` shows the registered cases; ``python -m
verification run --level ci`` runs them and writes metrics, arrays and an
HTML/PDF report. Importing this package registers the cases.
"""
