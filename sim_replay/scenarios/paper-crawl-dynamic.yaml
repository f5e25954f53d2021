# The crawl with the load from the trajectory instead of the paper's
# constant F, M: F = m (g - a), M = 0, with the paper's 250 N of weight.
name: paper-crawl-dynamic
load_model: dynamic
mass: 25.484         # kg: 250 N / 9.81
