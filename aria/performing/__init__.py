"""A performance end to end: the glue that ``aria render`` and ``aria perform``
share (:mod:`.production`), the offline video with sound (:mod:`.render`),
the live window with devices, IFP and VMC out (:mod:`.live`) and the kiosk's
attract loop (:mod:`.kiosk`). See ``docs/perform.md``."""
