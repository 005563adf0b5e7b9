"""gaitlab: GPU-batched JAX evaluation of humanoid push recovery on sparse footholds.

The method under test is Kojio et al., "Footstep Modification Including Step Time and Angular
Momentum Under Disturbances on Sparse Footholds". Modules cite the paper's equation numbers.
"""

__version__ = "0.1.0"
