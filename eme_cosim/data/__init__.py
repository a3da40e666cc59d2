"""Data handling shared by every part of eme-cosim: tables (CSV), normalisation, input paths."""
