"""Example QGroundControl plans shipped with hexsitl (package data: ``*.plan``)."""
