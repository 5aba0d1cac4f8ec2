"""FMI import: any FMI 2.0 / 3.0 co-simulation FMU as a cosim component (fmpy), port maps
from our names, units, signs and offsets to a vendor FMU's. Knows nothing of hydraulics."""
