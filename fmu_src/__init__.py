"""pythonfmu slave sources for GGNavigator and GGTruth (package data; built by build_fmu.py)."""
