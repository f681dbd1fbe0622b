"""Results on disk: written (:mod:`.results`), with how they were made (:mod:`.provenance`), read back and gone
on from (:mod:`.resume`), reproduced (:mod:`.rerun`)."""
