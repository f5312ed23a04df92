"""Scripted and learned policies for the rover-rescue environments."""
