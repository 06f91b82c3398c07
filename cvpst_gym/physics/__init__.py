"""The physics core: vehicle, engine, CVPST and step-ratio gearbox, as batch-first NumPy functions.

Every function takes scalars or arrays (one value per simulated car) and returns the broadcast
shape. The simulator, the Gymnasium environment and the native vector environment all call these
functions; nothing else in the project implements physics.
"""
