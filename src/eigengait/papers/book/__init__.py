"""Reproductions of the book *Fast Motions in Biomechanics and Robotics* (Diehl and
Mombaur, eds., LNCIS 340, Springer 2006): one module per chapter used (the chapters are in
``shared/seeds/book/``; spring-mass running and the compass gait are summarised in the
spec)."""
