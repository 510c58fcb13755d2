"""Helpers shared by test modules (importable as ``helpers``: pytest.ini puts tests/ on sys.path)."""
