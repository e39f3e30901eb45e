# Immobile rail: zero rail mobility in every direction. Used for the single-mode
# checks of doc/model.md (check 1: rigid rail, Thompson 2016 review eq. 2.5) and for
# isolating the wheel's contribution.
name: rigid
beam: rigid
