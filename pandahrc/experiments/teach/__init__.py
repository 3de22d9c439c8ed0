"""The teaching session (``make demo``): every paper in one kinesthetic-teaching run, on the node
chain or the direct loop."""
