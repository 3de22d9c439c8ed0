"""The kinesthetic-teaching session that runs the whole suite (``teach_session`` scenario)."""
