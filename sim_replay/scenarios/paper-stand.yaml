# Standing on all six legs under the paper's load: no gait, so the reduced
# method (a tripod's) does not apply and every tick takes the exact QP.
name: paper-stand
gait: stand
reach: 0.10
load: [-5, 10, -250, 3, 1, 2]
