"""The ``pandahrc`` command line: thin equivalents of the ros2 verbs missing on PyPI."""
