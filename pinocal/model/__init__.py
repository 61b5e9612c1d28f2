"""The arm: robot loading, D-H tables, error models, kinematics (Pinocchio reference and
batched engine), corrected URDF.
"""
