"""The runtime around the pure world/ and agents/, in layers, each importing only those below:

net (wire, buses) <- mission (scenario, wiring, hosts) <- sim, live (the two runtimes)
<- viz, ops, lab (viewer, operations, experiments) <- cli.
"""
