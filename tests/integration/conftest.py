"""The ecosystem's libraries on our envs: run by ``scripts/integration.sh`` in a venv per library.

Each module skips when its library is not installed (the main venv has none of them).
"""
