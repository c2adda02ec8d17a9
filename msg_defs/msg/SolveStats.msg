# Summary of a finished solve.

# Seed whose ladder produced the solution, and how many seeds were tried.
int64 seed
uint32 seeds_tried

# Stages solved out of the stages of the successful ladder.
uint32 stages_solved
uint32 stage_count

# Interior-point iterations summed over every stage of every seed tried.
uint32 iterations

# Wall time of the whole request, s.
float64 wall_time

float64 final_objective
float64 final_eps
string backend

# Problem size as the solver sees it (thesis Table 4.1).
uint32 variables
uint32 equality_constraints
uint32 inequality_constraints
uint32 complementarities

# Independent check of the solution against its constraints.
bool verified
float64 max_dynamics_residual
float64 max_complementarity

# Per-stage statistics of the successful ladder.
StageStats[] stages
