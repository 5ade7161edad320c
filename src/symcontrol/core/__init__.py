"""The bottom layer: what every other layer may use and which knows none of them.

Errors and argument checks (:mod:`.errors`, :mod:`.checks`), the memory budget and what a
run costs (:mod:`.resources`), the progress callback (:mod:`.progress`), the version
(:mod:`.version`), memory-mapped arrays read a piece at a time (:mod:`.mapped`), the
file format every saved object shares (:mod:`.archive`) and the text and HTML reprs of the
library's values (:mod:`.reprs`). It imports nothing of symcontrol.
"""
