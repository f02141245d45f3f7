"""The C sources of the native GGNavigator FMUs (package data; see native/README.md)."""
