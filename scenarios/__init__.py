"""Shipped scenario files (package data; the folder is the top-level scenarios/)."""
