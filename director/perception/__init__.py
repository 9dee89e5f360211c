"""The characters' visual perception (thesis ch 6): saliency maps of what their
eyes see (:mod:`director.perception.saliency`, pure numpy/scipy)."""
