# The paper's crawl (section V) with the stated deviations that make it
# feasible on AK80-9 motors (docs/design.md section 2). Every key is optional.
name: paper-crawl
radius: 3.5          # m: the circle in the X-Y plane
speed: 0.04          # m/s along it (the paper gives none)
amplitude: 0.02      # m: h(t) = l1 + l3 + A sin(pi t) (the paper's "A = 2" cannot be metres)
tp: 0.2              # s: tripod 9 tp, double support 2 tp
reach: 0.10          # m: nominal horizontal foot distance from the hip
step_height: 0.04    # m: swing arc
load: [-5, 10, -250, 3, 1, 2]   # the paper's F (N) and M (N m) on the body
delta: linear        # linear (the paper) or smooth
