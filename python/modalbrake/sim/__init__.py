"""Closed-loop simulation, shared by the braking study and the SSM demo: the reference
motions (:mod:`.reference`), the plant (:mod:`.plant`) and the controllers that track a
motion, brake at a trigger and measure the stop (:mod:`.simulation`)."""
