/* Model 'double-mesh-helical-I': argument layout of the generated functions (written by modelgen). */
#ifndef DOUBLE_MESH_HELICAL_I_MODEL_INFO_H
#define DOUBLE_MESH_HELICAL_I_MODEL_INFO_H

/* Every function takes (t, x, p): t time, x the state, p the parameters.
 * Scaled form (no suffix): tau = omega_h t, x / L, p[0] = Omega / omega_h.
 * SI form (suffix _si): t in s, SI state, p[0] = Omega in rad/s.
 * <prefix>_scales(p) returns [omega_h, L]. */
#define MODEL_N_STATES 10
#define MODEL_N_PARAMS 19
#define MODEL_N_OUTPUTS 24
static const char *model_state_names[] = {"u1", "u2", "z1", "z2", "u3", "u1_dot", "u2_dot", "z1_dot", "z2_dot", "u3_dot"};
static const char *model_parameter_names[] = {"Omega", "beta_deg", "r1", "r2", "J_a1", "J_a2", "J_b1", "J_b2", "m1", "m2", "k_mesh", "k_shaft", "k_axial", "w", "T1", "kappa", "zeta", "phase_1", "phase_2"};
static const char *model_output_names[] = {"u1", "u2", "u3", "u4", "z1", "z2", "u1_dot", "u2_dot", "u3_dot", "u4_dot", "z1_dot", "z2_dot", "w_u1", "k_u1", "Fe_u1", "F_u1", "w_u2", "k_u2", "Fe_u2", "F_u2", "F_u3", "F_u4", "F_z1", "F_z2"};
static const double model_parameter_defaults[] = {1.0, 15.0, 0.1, 0.1, 0.09, 0.09, 0.09, 0.09, 36.0, 36.0, 500000000.0, 1000000000.0, 1000000000.0, 8e-05, 100.0, 0.2, 0.05, 0.0, 0.0};

#endif /* DOUBLE_MESH_HELICAL_I_MODEL_INFO_H */
