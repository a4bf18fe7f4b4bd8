"""The experiments layer: one tracking run (:mod:`.run`), the sweep (:mod:`.sweep`), the paper's claims (:mod:`.paper`)."""
