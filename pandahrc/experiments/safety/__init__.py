"""Papers IV and V's experiments on the node suite: the egg (Cartesian filter) and the head
(null-space filter), their scripted people and obstacles, and their metrics."""
