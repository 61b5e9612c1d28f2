"""What a measurement is: one module per observation kind (residual, Jacobian, nuisance,
whitening, initial guess), and the measurement file.
"""
