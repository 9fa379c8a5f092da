"""The studies: campaigns, reports and the notebooks' back-ends built on the closed loop of :mod:`sim`."""
