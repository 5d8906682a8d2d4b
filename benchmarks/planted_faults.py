"""A register of planted faults: each a small patch (one search/replace on one file) that
breaks a piece of physics, the tests that must catch it, and why. Run by hand, not in CI:

    python benchmarks/planted_faults.py            # every fault; prints the table
    python benchmarks/planted_faults.py --list     # the register
    python benchmarks/planted_faults.py --only NAME [--only NAME2 ...]
    python benchmarks/planted_faults.py --markdown results/planted_faults.md

Each fault is applied in a fresh temporary copy of the repository (tibpm/, tests/, scenes/,
results/, pyproject.toml), and only its tests are run there (``pytest -x -n 0``,
``PYTHONPATH`` the copy), so the worktree is never touched. A fault is *caught* when a test fails with the fault
in (not when the patch does not apply: that stops the script, naming the fault). Every new
term, law or scene adds its faults here in the same change.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COPIED = ("tibpm", "tests", "scenes", "results", "pyproject.toml")


@dataclass(frozen=True)
class Fault:
    name: str
    path: str          # file, relative to the repository root
    old: str           # the text replaced (must occur exactly once)
    new: str
    tests: tuple       # pytest node ids that must catch it
    why: str


F = Fault
LAWS, ENG, SC = "tibpm/laws/", "tibpm/engine/", "tibpm/scenes/"
T_LAWS = "tests/laws/test_laws.py"
FAULTS = [
    # ------------------------------------------------------------------ laws
    F("maxwell_exponential_tau_doubled", LAWS + "base.py",
      "z = dt * k * inv_mu", "z = 0.5 * dt * k * inv_mu",
      (T_LAWS + "::test_one_bond_matches_exact_piecewise_linear_response",),
      "a Maxwell arm's τ taken as 2τ in the exponential update: the one-bond response to a "
      "piecewise-linear strain is exact, so it moves off the closed form"),
    F("maxwell_trapezoidal_full_step", LAWS + "base.py",
      "h = 0.5 * dt * inv_mu  # inf", "h = dt * inv_mu  # inf",
      (T_LAWS + "::test_one_bond_matches_exact_piecewise_linear_response",
       T_LAWS + "::test_trapezoidal_error_is_second_order_not_rounding"),
      "the trapezoidal (Crank–Nicolson) arm uses Δt/μ for Δt/2μ: first-order, off the exact response"),
    F("elastic_spring_one_percent_stiff", LAWS + "maxwell.py",
      "np.concatenate([a, b, [self.k_e]])", "np.concatenate([a, b, [1.01 * self.k_e]])",
      (T_LAWS + "::test_no_arm_is_a_spring",),
      "the elastic spring (and every Maxwell k_e) 1 % stiffer: σ = k ε checked to round-off"),
    F("burgers_exponential_fast_mode_weight", LAWS + "burgers.py",
      "g0 = k_m * (w_f * ph_s + w_s * ph_f)", "g0 = k_m * (w_f * ph_s + 0.9 * w_s * ph_f)",
      (T_LAWS + "::test_burgers_equals_two_maxwell_arms",),
      "the exponential Burgers update's stress gain off by 10 % in its fast mode"),
    F("burgers_trapezoidal_kelvin_sign", LAWS + "burgers.py",
      "p10 = (q / A) * (1.0 + p00)", "p10 = (q / A) * (1.0 - p00)",
      (T_LAWS + "::test_burgers_trapezoidal_equals_two_trapezoidal_maxwell_arms",),
      "the trapezoidal Burgers update's Kelvin row with a sign flipped"),
    F("kelvin_voigt_dashpot_halved", LAWS + "kelvin_voigt.py",
      'self.params["mu"] / float(dt)', '0.5 * self.params["mu"] / float(dt)',
      ("tests/laws/test_kelvin_voigt.py::test_one_bond_constant_rate_and_oscillation",),
      "the Kelvin–Voigt dashpot at half its viscosity: the constant-rate stress k ε + μ ε̇"),
    F("arms_loss_modulus_closed_form", LAWS + "arms.py",
      "gpp = gpp + k / (x + inv)", "gpp = gpp + 0.9 * k / (x + inv)",
      (T_LAWS + "::test_single_bond_moduli_of_material_1",),
      "the Maxwell arms' closed-form G″ 10 % low: the one bond's fitted G″ against it"),
    F("scaling_keeps_k_e", LAWS + "scaling.py",
      "out[key] = [x / factor for x in v] if isinstance(v, list) else v / factor",
      "out[key] = [x / factor for x in v] if isinstance(v, list) else v",
      ("tests/analysis/test_calibrate.py::test_scale_params",),
      "the material → bond rule forgets the scalar parameters (k_e) when dividing by β"),
    # ------------------------------------------------------------------ bonds
    F("bending_moment_halved", ENG + "kinematics.py",
      "n, scale(g_b, s_b))", "n, scale(0.5 * g_b, s_b))",
      ("tests/engine/test_bond_moments.py::test_pure_bending_moment_is_stiffness_times_rotation",
       "tests/engine/test_cantilever.py::test_engine_cantilever_settles_to_the_closed_form"),
      "I/L halved for bending, twist kept: a uniform scaling the path comparisons keep"),
    F("shear_torque_lever_short", ENG + "kinematics.py",
      "torque_i = scale(levers[0], arm)", "torque_i = scale(0.9 * levers[0], arm)",
      ("tests/engine/test_cantilever.py::test_engine_cantilever_settles_to_the_closed_form",),
      "the shear force's torque on i at 0.9 of its lever arm: the cantilever's joints turn "
      "off the closed form of the discrete chain"),
    F("twist_alpha_dropped", ENG + "kinematics.py",
      "lv(self.alpha * 2.0 * g_b * s_tw)", "lv(2.0 * g_b * s_tw)",
      ("tests/engine/test_bond_moments.py::test_pure_twisting_moment_is_stiffness_times_rotation",),
      "the twisting moment without α: α k J/L θ is the closed form"),
    F("shear_force_alpha_dropped", ENG + "kinematics.py",
      "f_t = scale(lv(self.alpha * g_n), s_t)", "f_t = scale(lv(g_n), s_t)",
      ("tests/engine/test_deforming_cell.py::test_simple_shear_sine_gives_alpha_over_two",),
      "the shear force without α: the periodic cubic lattice's G = α k/2"),
    # ------------------------------------------------------------------ contacts
    F("hertz_normal_damping_halved", ENG + "contact_law.py",
      "g_n = HERTZ_DAMPING * beta * ti.sqrt(s_n * m_star)",
      "g_n = 0.5 * HERTZ_DAMPING * beta * ti.sqrt(s_n * m_star)",
      ("tests/engine/test_contacts.py::test_hertz_impact_duration_and_restitution",),
      "the Hertz normal damping halved: the restitution of an impact"),
    F("hertz_force_without_four_thirds", ENG + "contact_law.py",
      "f_elastic = 4.0 / 3.0 * e_star * a * delta", "f_elastic = e_star * a * delta",
      ("tests/engine/test_contacts.py::test_hertz_impact_duration_and_restitution",),
      "the Hertz force without 4/3: the impact duration 2.87 (m*²/(R* E*² v))^{1/5}"),
    F("linear_contact_damping_halved", ENG + "contact_law.py",
      "g_n = 2.0 * beta * ti.sqrt(k_n * m_star)", "g_n = beta * ti.sqrt(k_n * m_star)",
      ("tests/engine/test_contacts.py::test_linear_spring_dashpot_restitution_and_duration",),
      "the linear spring-dashpot's damping halved: its restitution"),
    F("coulomb_cap_ten_percent_high", ENG + "contact_law.py",
      "cap = mu * ti.max(f_n, 0.0)", "cap = 1.1 * mu * ti.max(f_n, 0.0)",
      ("tests/engine/test_walls.py::test_sphere_slides_above_seven_halves_mu",
       "tests/engine/test_contacts.py::test_coulomb_cap_and_history_kept_across_steps_and_rebuilds"),
      "Coulomb's cap at 1.1 μ F_n: the sliding sphere's acceleration g (sin θ − μ cos θ)"),
    F("sphere_inertia_half", "tibpm/sample/system.py",
      "inertia = 0.4 * mass * radius ** 2", "inertia = 0.5 * mass * radius ** 2",
      ("tests/engine/test_rolling_resistance.py::test_rolling_threshold",
       "tests/engine/test_walls.py::test_sphere_rolls_down_an_incline_without_slip"),
      "a sphere's moment of inertia 0.5 m r² (a cylinder's): the rolling acceleration 5/7 g sin θ"),
    F("rolling_torque_halved", ENG + "contact_law.py",
      "torque = r_star * n.cross(f_r)", "torque = 0.5 * r_star * n.cross(f_r)",
      ("tests/engine/test_rolling_resistance.py",),
      "the rolling-resistance torque at half its lever: the threshold slope and the decay"),
    # ------------------------------------------------------------------ walls
    F("plane_distance_one_percent", ENG + "wall_shapes.py",
      "dist = r.dot(a)\n", "dist = 1.01 * r.dot(a)\n",
      ("tests/engine/test_wall_overlap_forces.py", "tests/engine/test_walls.py"),
      "a plane's distance 1 % long: the overlap and so the force of a resting sphere"),
    F("cylinder_inside_radius_long", ENG + "wall_shapes.py",
      "n, dist = -n, radius - rho", "n, dist = -n, 1.05 * radius - rho",
      ("tests/engine/test_wall_overlap_forces.py",
       "tests/engine/test_walls.py::test_sphere_bounces_inside_a_cylinder"),
      "the inside cylinder 5 % wider than its radius"),
    F("cylinder_outside_radius_long", ENG + "wall_shapes.py",
      "dist = rho - radius", "dist = rho - 1.05 * radius",
      ("tests/engine/test_wall_overlap_forces.py",),
      "the outside cylinder 5 % thicker than its radius (only the path comparisons saw it before)"),
    F("disc_rim_too_wide", ENG + "wall_shapes.py",
      "if rho > radius:", "if rho > 1.2 * radius:",
      ("tests/engine/test_wall_overlap_forces.py",
       "tests/engine/test_wall_shapes.py::test_disc_face_carries_and_rim_lets_fall"),
      "the disc's face reaching 1.2 radii: a sphere past its rim is carried"),
    F("rectangle_half_width_doubled", ENG + "wall_shapes.py",
      "t = r.dot(w) / w.norm_sqr()", "t = 0.5 * r.dot(w) / w.norm_sqr()",
      ("tests/engine/test_wall_overlap_forces.py",
       "tests/engine/test_wall_shapes.py::test_rectangle_carries_inside_and_not_beyond_its_sides"),
      "the rectangle twice as wide along w as its size"),
    F("triangle_barycentric_swapped", ENG + "wall_shapes.py",
      "q = a + ab * (vb * denom) + ac * (vc * denom)",
      "q = a + ab * (vc * denom) + ac * (vb * denom)",
      ("tests/engine/test_wall_overlap_forces.py",
       "tests/engine/test_wall_shapes.py::test_stl_box_carries_spheres_with_one_contact_each"),
      "a mesh triangle's closest face point with its barycentric weights swapped"),
    # ------------------------------------------------------------------ other terms
    F("breakage_tensile_stress_low", ENG + "terms/breakage.py",
      "sigma = f_n / area", "sigma = 0.9 * f_n / area",
      ("tests/engine/test_breakage.py::test_bond_breaks_at_the_predicted_step",),
      "the bond's tensile stress 10 % low: it breaks steps late"),
    F("breakage_strain_limit_late", ENG + "terms/breakage.py",
      "(dist - rest) / rest > strain", "(dist - rest) / rest > 1.01 * strain",
      ("tests/engine/test_breakage.py::test_bond_breaks_at_the_predicted_step",),
      "the strain criterion 1 % late: the predicted step of breakage"),
    F("renewal_off", ENG + "terms/renewal.py",
      "if sim.step_count >= self.next_renewal:", "if False:",
      ("tests/engine/test_bond_renewal.py::test_pulled_pair_renews_at_the_check_and_restarts_from_zero",),
      "bond renewal never runs: the pulled pair's bond keeps stretching past the limit"),
    F("renewal_keeps_old_history", ENG + "terms/renewal.py",
      "hist[slots] = 0.0", "hist[slots] = hist[slots]",
      ("tests/engine/test_bond_renewal.py::test_pulled_pair_renews_at_the_check_and_restarts_from_zero",),
      "a new bond keeps the broken bond's history in its slot: not stress-free"),
    F("renewal_new_bonds_prestretched", ENG + "terms/renewal.py",
      "geom[slots] = np.stack([length, rb,", "geom[slots] = np.stack([length / 1.02, rb,",
      ("tests/engine/test_bond_renewal.py::test_affine_strain_replaces_the_bonds_past_the_limit_by_stress_free_ones",),
      "new bonds formed at a reference length 2 % short of the present one: they pull at once"),
    F("contact_reach_ignored", ENG + "terms/contacts.py",
      "delta = reach * (radius[i] + radius[j]) - dist", "delta = radius[i] + radius[j] - dist",
      ("tests/engine/test_contact_reach.py",),
      "a contact core's overlap taken from the full radii: the pair touches too early"),
    F("local_damping_halved", ENG + "terms/damping.py",
      "f_out[c] -= alpha * ti.abs(force[c])", "f_out[c] -= 0.5 * alpha * ti.abs(force[c])",
      ("tests/engine/test_local_damping.py",),
      "local damping at α/2: the damped fall's (1 − α) g"),
    F("gravity_weight_not_real_under_mass_scaling", ENG + "terms/gravity.py",
      "(self.g / self.mass_scale).tolist()", "self.g.tolist()",
      ("tests/engine/test_engine_terms.py::test_hanging_particle_is_held_by_its_real_weight",),
      "gravity on the scaled mass: a mass-scaled hanging particle pulls S × its weight"),
    F("gravity_one_percent_weak", ENG + "terms/gravity.py",
      "return g[None] / inv_mass[p], ", "return 0.99 * g[None] / inv_mass[p], ",
      ("tests/engine/test_engine_terms.py::test_gravity_free_fall_is_exact",),
      "g 1 % weak: free fall is exact under Verlet"),
    F("volumetric_pressure_ten_percent_low", ENG + "terms/volumetric.py",
      "\n                tension = k[None] * (volume[i]",
      "\n                tension = 0.9 * k[None] * (volume[i]",
      ("tests/engine/test_volumetric_term.py::test_forces_are_minus_the_energy_gradient",
       "tests/engine/test_volumetric_term.py::test_cubic_lattice_moduli_and_poisson_ratio"),
      "the volumetric term's forces 10 % below its energy's gradient"),
    F("volumetric_dilatation_wrong_weight", ENG + "terms/volumetric.py",
      "theta[j] += bond[b][2] * ext", "theta[j] += bond[b][1] * ext",
      ("tests/engine/test_volumetric_term.py::test_forces_are_minus_the_energy_gradient",),
      "the j end's dilatation with the i end's weight: on the cubic lattice c_i = c_j (the "
      "trace test cannot see it); on a random packing the forces leave the numpy gradient"),
    F("nodal_volume_pressure_low", ENG + "terms/nodal_volume.py",
      "return 0.25 * k[None] * s", "return 0.2 * k[None] * s",
      ("tests/engine/test_nodal_volume_term.py::test_forces_are_minus_the_energy_gradient_in_numpy_and_taichi",),
      "the nodal-volume pressure 20 % low: forces against the tessellation energy's gradient"),
    F("bulk_law_strain_low", ENG + "terms/nodal_volume_law.py",
      "update(p, 0, 1, th - theta[p])", "update(p, 0, 1, 0.9 * (th - theta[p]))",
      ("tests/engine/test_nodal_volume_bulk_law.py::test_bulk_law_adds_its_own_complex_modulus",),
      "the bulk law fed 90 % of the volumetric strain: the cell's added complex modulus"),
    # ------------------------------------------------------------------ deforming cell
    F("cell_image_velocity_halved", ENG + "cell.py",
      "h_rate[None] = (f_now - f_prev) @ h0[None] / dt",
      "h_rate[None] = (f_now - f_prev) @ h0[None] / (2.0 * dt)",
      ("tests/engine/test_deforming_cell.py::test_simple_shear_sine_gives_alpha_over_two",),
      "the periodic image's velocity −dH/dt m halved: the viscous part of the sheared cell"),
    F("cell_start_without_half_kick", ENG + "cell.py",
      "start = ti.select(t_new < 0.5 * dt, 2.0, 1.0)", "start = ti.select(t_new < 0.5 * dt, 1.0, 1.0)",
      ("tests/engine/test_deforming_cell.py",),
      "the cell's affine acceleration not doubled at t = 0: the particles lag the cell"),
    # ------------------------------------------------------------------ scenes
    F("rheometer_inertia_correction_dropped", SC + "oscillatory_shear.py",
      'storage=gp + res["inertia_correction"], loss=gpp', "storage=gp, loss=gpp",
      ("tests/scenes/test_inertia_correction.py",),
      "the sample's inertia not added back to G′: 0.8–1.4 % in the default scene"),
    F("network_bending_stiffness_halved", "tibpm/mechanics/network_solver.py",
      "g_b = g_n * 0.25 * system.bond_radius ** 2", "g_b = g_n * 0.125 * system.bond_radius ** 2",
      ("tests/engine/test_cantilever.py::test_network_cantilever_is_the_discrete_closed_form",),
      "the static solver's bending stiffness I/L halved: the cantilever's solve against the "
      "joint sums of the discrete chain"),
    F("chain_beam_shear_gap_dropped", "tibpm/mechanics/chain_beam.py",
      "    du = 0.5 * length * (theta[:-1] + theta[1:]) + force * length / (alpha * k * area)",
      "    du = 0.5 * length * (theta[:-1] + theta[1:])",
      ("tests/engine/test_cantilever.py::test_network_cantilever_is_the_discrete_closed_form",),
      "the chain's closed form without its shear gap (pure Euler–Bernoulli joints): off the "
      "tip polynomial and the network solve"),
    F("slab_beta_closed_form", "tibpm/mechanics/micro_macro.py",
      "(n - 1) / (2 * n - 3)", "(n - 1) / (2 * n - 2)",
      ("tests/mechanics/test_micro_macro.py::test_static_network_solve_gives_the_closed_form_slab_beta",),
      "the cubic slab's β = α(N−1)/(2N−3) with 2N−2: the network solve against it"),
    F("layer_wave_plate_mass_doubled", "tibpm/mechanics/layer_wave.py",
      "w ** 2 * 0.5 * deficit * h / area", "w ** 2 * deficit * h / area",
      ("tests/mechanics/test_layer_wave.py::test_slab_wave_model_against_exact_lattice",),
      "the standing-wave prediction with the whole plate-side mass deficit, not half"),
    F("linear_prediction_arm_tau_doubled", "tibpm/mechanics/linear_prediction.py",
      "out = out - k_i * tau_i * np.expm1(-s / tau_i)",
      "out = out - k_i * tau_i * np.expm1(-0.5 * s / tau_i)",
      ("tests/mechanics/test_linear_prediction.py::test_one_maxwell_arm_ramp_then_hold",),
      "the extrusion's exact prediction (Boltzmann over the ramp) with a wrong relaxation"),
    F("confined_modulus_without_bulk", "tibpm/mechanics/linear_prediction.py",
      '"k_e": factor * k_e + float(bulk)', '"k_e": factor * k_e',
      ("tests/mechanics/test_linear_prediction.py::test_column_with_parallel_bulk_is_a_zener_solid",),
      "the column's confined modulus without the volumetric term's K"),
    F("rheometer_plate_area_ten_percent_large", SC + "rheometer_slab.py",
      "stress.append(-forces[PLATE_TOP, self.axis] / self.area)",
      "stress.append(-forces[PLATE_TOP, self.axis] / (1.1 * self.area))",
      ("tests/scenes/test_rheometer.py::test_material1_shear_matches_the_law_under_60_s",),
      "the rheometer's stress over a plate area × 1.1: G*_sim/β against the law"),
    F("extrusion_plate_stress_area", SC + "extrusion.py",
      'stress = np.asarray(rows["plate_force"], float) / g["area"]',
      'stress = np.asarray(rows["plate_force"], float) / (1.05 * g["area"])',
      ("tests/scenes/test_process_scenes.py::test_extrusion_plate_stress_follows_the_exact_prediction",),
      "the extrusion's plate stress over a cup area × 1.05: against M × Boltzmann(G_law)"),
    F("cup_default_walls_fixed", SC + "cup.py",
      "e = max(float(floor), scaled)", "e = float(floor)",
      ("tests/scenes/test_extreme_refusals.py::test_default_walls_follow_the_laws_glassy_modulus",),
      "the cup's default walls back at a fixed 1e8 Pa whatever the law: a glassy modulus of "
      "1e8 Pa gets walls as soft as itself (warned, 2.1 % off the imposed prediction)"),
    F("wall_compliance_one_wall", "tibpm/mechanics/wall_compliance.py",
      "n_c = n_walls * c_wall", "n_c = c_wall",
      ("tests/mechanics/test_wall_compliance.py::test_elastic_law_meets_the_travel_equations_root",),
      "the walled ramp counts one wall's overlap where the plate and the bottom both indent: "
      "the travel equation's root of an elastic law missed"),
    F("wall_check_ramp_ignored", SC + "cup.py",
      "    if ramp is not None:\n        error, at, stiffer", "    if False:\n        error, at, stiffer",
      ("tests/scenes/test_extreme_refusals.py::test_walls_taking_over_half_a_percent_are_warned_on_the_terminal_and_in_the_record",
       "tests/scenes/test_extreme_refusals.py::test_default_walls_follow_the_laws_glassy_modulus"),
      "the extrusion's wall check back at the share of the strain at the end of the "
      "compression: the lag of the first samples (2.8 % measured) estimated at 0.7 %, a glassy "
      "law's 1.2 % not warned about"),
    F("walled_contacts_never_released", "tibpm/mechanics/network_solver.py",
      "        if not pulling.any():\n            break", "        if True:\n            break",
      ("tests/mechanics/test_walled_response.py::test_random_cup_energy_equals_the_contact_forces_and_no_wall_pulls",),
      "the frictionless walls held as bilateral: contacts that pull kept (a wall cannot pull)"),
    F("walled_plate_moves_half", "tibpm/mechanics/network_solver.py",
      "np.where((axis == la) & (upper == 1), -h_ref, 0.0)",
      "np.where((axis == la) & (upper == 1), -0.5 * h_ref, 0.0)",
      ("tests/mechanics/test_walled_response.py::test_cubic_lattice_walled_is_c11_in_every_geometry",),
      "the cup's plate moved by half the plate strain's travel: σ/ε off C11 = 1 of the cubic lattice"),
    F("layer_side_fraction_halved", "tibpm/mechanics/linear_prediction.py",
      "side_layer * perimeter / area)", "side_layer * perimeter / area / 2)",
      ("tests/mechanics/test_walled_response.py::test_layer_corrected_factor_adds_the_layers_fractions",),
      "the side walls' layer counted over half the perimeter"),
    F("column_settlement_third", "tibpm/mechanics/linear_prediction.py",
      "return density * g * height ** 2 / 2.0 * j", "return density * g * height ** 2 / 3.0 * j",
      ("tests/mechanics/test_linear_prediction.py::test_column_settlement",),
      "the gravity column's settlement ρ g H²/2 J(t) taken as ρ g H²/3 J(t)"),
    F("gravity_flow_wall_perimeter_halved", SC + "gravity_flow.py",
      "perimeter = float(2 * ((hi[0] - lo[0]) + (hi[1] - lo[1])))",
      "perimeter = float(((hi[0] - lo[0]) + (hi[1] - lo[1])))",
      ("tests/scenes/test_gravity_flow_readout.py",),
      "the cup's wall shear read out over half its perimeter (the scene tests ask only "
      "τ_walls > 0)"),
    F("free_vibration_time_axis_stretched", SC + "free_vibration.py",
      "times.append(s.time)", "times.append(1.001 * s.time)",
      ("tests/laws/test_kelvin_voigt.py::test_free_vibration_scene_decays_at_the_damped_oscillator_rate",),
      "the free-vibration record's time axis 0.1 % long: the damped oscillator's rate and "
      "frequency (the discrete ones to 1e-9)"),
    F("richardson_first_order_wrong", SC + "size_convergence.py",
      "first = float((h2 * m3 - h3 * m2) / (h2 - h3))",
      "first = float((h2 * m2 - h3 * m3) / (h2 - h3))",
      ("tests/scenes/test_size_convergence.py::test_richardson_recovers_a_known_limit",),
      "the size-convergence extrapolation's first-order estimate with its weights swapped"),
    F("cell_virial_stress_volume", ENG + "cell.py",
      "return f.T @ d / abs(np.linalg.det(self.matrix()))",
      "return f.T @ d / abs(1.01 * np.linalg.det(self.matrix()))",
      ("tests/scenes/test_periodic_cell.py::test_cubic_lattice_closed_forms",),
      "the periodic cell's read-out stress over a volume 1 % large: G = α k/2 closed form"),
    # ------------------------------------------------------------------ checkpoints
    F("checkpoint_resume_skips_restore", SC + "checkpoints.py",
      'sim.restore(self.resumed["source_path"])', 'pass  # restore skipped',
      ("tests/scenes/test_scene_checkpoints.py::test_sigkill_between_checkpoints_and_resumed",),
      "a run resumed inside a phase goes on from the phase's start state, not the checkpoint's"),
    F("checkpoint_flowing_volume_host_state", ENG + "checkpoint.py",
      '    "FlowingNodalVolume": ("next_rebuild", "rebuilds", "rebuild_seconds"),\n', '',
      ("tests/scenes/test_scene_checkpoints.py::test_process_scene_stopped_in_a_phase_and_resumed"
       "[squeeze_flow-squeeze]",),
      "the flowing nodal term's next rebuild step and count not in the checkpoint: a resumed "
      "squeeze rebuilds its tetrahedra at other steps"),
    F("sweep_task_checkpoint_unread", "tibpm/study/worker.py",
      "                    resumed = state\n", "                    resumed = None\n",
      ("tests/study/test_study.py::test_killed_worker_task_resumes_from_its_checkpoint",),
      "a sweep task retried after its worker died starts from zero, not from its checkpoint"),
    # ------------------------------------------------------------------ readers
    F("reader_phase_cos_sin_swapped", "tibpm/analysis/rheocolumns.py",
      'v["complex"] * math.cos(v["phase"]), v["complex"] * math.sin(v["phase"])',
      'v["complex"] * math.sin(v["phase"]), v["complex"] * math.cos(v["phase"])',
      ("tests/analysis/test_rheometer_files.py::test_each_layout_reads_to_the_same_moduli",),
      "(|G*|, δ) files read with cos and sin swapped"),
    F("reader_tan_delta_not_squared", "tibpm/analysis/rheocolumns.py",
      'math.sqrt(1.0 + v["tan"] ** 2)', 'math.sqrt(1.0 + v["tan"])',
      ("tests/analysis/test_rheometer_files.py::test_each_layout_reads_to_the_same_moduli",),
      "(|G*|, tan δ) files: G′ = |G*|/√(1 + tan δ)"),
    F("reader_eta_swapped", "tibpm/analysis/rheocolumns.py",
      'return w, w * v["eta2"], w * v["eta1"]', 'return w, w * v["eta1"], w * v["eta2"]',
      ("tests/analysis/test_rheometer_files.py::test_each_layout_reads_to_the_same_moduli",),
      "(η′, η″) files: G′ = ω η″ read as ω η′"),
    F("reader_hz_not_converted", "tibpm/analysis/rheocolumns.py",
      '"Hz": 2.0 * math.pi},', '"Hz": 1.0},',
      ("tests/analysis/test_rheometer_files.py",),
      "a frequency in Hz taken as rad/s"),
    F("reader_kpa_factor", "tibpm/analysis/rheocolumns.py",
      '"modulus": {"Pa": 1.0, "kPa": 1e3,', '"modulus": {"Pa": 1.0, "kPa": 1e2,',
      ("tests/analysis/test_rheometer_files.py",),
      "a modulus in kPa scaled by 100"),
    F("reader_netcdf_loss_is_storage", "tibpm/analysis/rheodata.py",
      '"G\'\'": gpp[i] * gppf}', '"G\'\'": gp[i] * gppf}',
      ("tests/analysis/test_calibrate.py::test_read_netcdf_record",),
      "a tibpm record's G″ read from storage_modulus"),
    F("reader_headerless_loss_column", "tibpm/analysis/rheodata.py",
      'Columns(index={"omega": 0, "storage": 1, "loss": 2},',
      'Columns(index={"omega": 0, "storage": 1, "loss": 3},',
      ("tests/analysis/test_calibrate.py::test_read_reptate",),
      "a header-less (RepTate) file's G″ read from its 4th column (a RepTate file's parameter "
      "line not skipped is no fault: the table reader drops it as a text line)"),
    # ------------------------------------------------------------ the kernel-stress material
    F("kernel_neighbours_frozen", ENG + "terms/kernel_stress.py",
      "return self.neighbours.steps_allowed(n, sim.dt)",
      "return self.neighbours.steps_allowed(n, sim.dt) if not self.neighbours.built else n",
      ("tests/engine/test_kernel_stress.py::test_neighbours_follow_the_particles",),
      "the kernel's neighbour list built once and never again: the particles keep the "
      "neighbours of the start (in a homogeneous squeeze any non-degenerate neighbourhood "
      "gives the exact gradient, so the sheared lattice's list is what sees it)"),
    F("kernel_bulk_off", ENG + "terms/kernel_stress.py",
      "stress = kf[None] * log_p * ti.Matrix.identity(ti.f64, 3)",
      "stress = 0.0 * kf[None] * log_p * ti.Matrix.identity(ti.f64, 3)",
      ("tests/engine/test_kernel_stress.py::test_squeeze_follows_the_lodge_fluid_at_large_strain",
       "tests/scenes/test_squeeze_kernel.py::test_volume_is_held",
       "tests/scenes/test_extrusion_die_kernel.py::test_barrel_density_is_held"),
      "the kernel material's bulk term off: nothing holds the volume"),
    F("kernel_mirror_self_image_dropped", ENG + "terms/kernel_stress.py",
      "a = image_force(i, i, k)", "a = 0.0 * image_force(i, i, k)",
      ("tests/engine/test_kernel_stress.py::test_squeeze_follows_the_lodge_fluid_at_large_strain",),
      "a particle's force from its own image in a mirror plane left out: the plate force"),
    F("kernel_arms_not_convected", "tibpm/mechanics/kernel_formulas.py",
      "convected = tau + dt * (grad @ tau + tau @ grad.transpose())", "convected = tau",
      ("tests/engine/test_kernel_stress.py::test_squeeze_follows_the_lodge_fluid_at_large_strain",),
      "the arms' upper-convected terms dropped (a linear Maxwell stress of D′): 1–3 % off the "
      "Lodge fluid at Wi ≤ 0.02"),
    F("kernel_gradient_uncorrected", ENG + "terms/kernel_stress.py",
      "b = a.inverse()", "b = 3.0 / (a[0, 0] + a[1, 1] + a[2, 2]) * ti.Matrix.identity(ti.f64, 3)",
      ("tests/engine/test_kernel_stress.py::test_velocity_gradient_is_exact_for_a_linear_field",),
      "the kernel gradient not corrected (B an isotropic normalisation): L wrong at the free "
      "surface and on a jittered lattice"),
    F("kernel_arm_source_one_percent_low", "tibpm/mechanics/kernel_formulas.py",
      "return e, lam * (1.0 - e)", "return e, 0.99 * lam * (1.0 - e)",
      ("tests/mechanics/test_kernel_stress_arms.py::test_oscillatory_shear_gives_the_laws_complex_modulus",),
      "each relaxing arm's source 1 % low: the kernel material's G*(ω) off the law's"),
    F("kernel_moment_floor_not_lifted", ENG + "terms/kernel_stress.py",
      "lift = ti.max(0.0, floor - ev[k])", "lift = 0.0 * ti.max(0.0, floor - ev[k])",
      ("tests/engine/test_kernel_stress.py::test_moment_floor_bounds_a_threads_corrected_gradient",),
      "the moment floor's eigenvalues not lifted (B the plain inverse of a nearly singular "
      "moment): a thread's corrected gradient unbounded again"),
    F("kernel_moment_floor_lifts_every_eigenvalue", ENG + "terms/kernel_stress.py",
      "lift = ti.max(0.0, floor - ev[k])", "lift = floor + 0.0 * ev[k]",
      ("tests/engine/test_kernel_stress.py::test_velocity_gradient_is_exact_for_a_linear_field",),
      "the moment floor added to every eigenvalue, B = (A + θ A₀ I)⁻¹: the gradient no longer "
      "exact where nothing needs lifting"),
    F("kernel_core_attractive", ENG + "terms/kernel_stress.py",
      "fij += core_force(i, j, d)", "fij -= core_force(i, j, d)",
      ("tests/engine/test_kernel_stress.py::test_core_repels_a_close_pair_elastically",),
      "the repulsive core's force with its sign flipped: a close pair pulled together"),
    F("kernel_density_memory_always", ENG + "terms/kernel_stress.py",
      "if ti.static(memory):", "if ti.static(True):",
      ("tests/engine/test_kernel_stress.py::test_number_density_bound_with_and_without_memory",),
      "density_memory = false ignored (J always set to the number-density bound): a particle "
      "compressed by a passing neighbour keeps the lower J after it has left"),
    F("kernel_density_volumes_from_rate_j", ENG + "terms/kernel_stress.py",
      "log_v[i] = log_p", "log_v[i] = log_j[i]",
      ("tests/engine/test_kernel_stress.py::test_number_density_bound_with_and_without_memory",),
      "without memory, the volumes (and the recorded J) from the rate J instead of the bounded "
      "J_p: they drift with it above what the number density allows"),
    # ------------------------------------------------------------ squeeze of material 1
    F("squeeze_volume_term_k_tenth", SC + "squeeze_flow.py",
      "term, info = process.cup_volumetric(scene, reference_modulus(scene, law))",
      "term, info = process.cup_volumetric(scene, 0.1 * reference_modulus(scene, law))",
      ("tests/scenes/test_squeeze_material1.py::test_small_strain_plate_stress_is_three_g_boltzmann",),
      "the squeeze's volume term at a tenth of the K its ν = 0.49 needs: the small-strain plate "
      "stress of material 1 against 3∫G ε̇ ds"),
    F("squeeze_linear_prediction_slow_arm_dropped", "tibpm/mechanics/squeeze_theory.py",
      "integral = k_e * t[..., 0] + np.sum(mu * -np.expm1(-t / lam), axis=-1)",
      "integral = k_e * t[..., 0] + np.sum((mu * -np.expm1(-t / lam))[..., 1:], axis=-1)",
      ("tests/scenes/test_squeeze_material1.py::test_small_strain_plate_stress_is_three_g_boltzmann",),
      "the small-strain squeeze prediction without material 1's slowest arm (τ = 1.21 s): "
      "the measured plate stress against it"),
    F("squeeze_reference_omega_ignored", SC + "squeeze_flow.py",
      'omega = scene["run"]["volumetric_reference_omega"] or scene["run"]["plate_speed"] / h0',
      'omega = scene["run"]["plate_speed"] / h0',
      ("tests/scenes/test_squeeze_material1.py::test_the_term_takes_its_poisson_ratio_against_the_modulus_at_the_reference_omega",),
      "run.volumetric_reference_omega ignored (|G*| at v/h₀: K 3.6 × low for material 1)"),
    F("squeeze_elastic_bulk_z_row", "tibpm/mechanics/squeeze_theory.py",
      "cz, cr = (4.0 / 3.0 + b, -4.0 / 3.0 + 2.0 * b)", "cz, cr = (4.0 / 3.0 + b, -2.0 / 3.0 + b)",
      ("tests/mechanics/test_squeeze_theory.py::test_linear_stress_with_an_elastic_bulk_modulus_has_its_limits",),
      "the elastic-bulk squeeze prediction's z-row coefficient of ε_r wrong: its limits K → ∞, "
      "K = 0 and the elastic 9KG/(3K + G)"),
    # ------------------------------------------------------------ gravity discharge, kernel stress
    F("gravity_kernel_bulk_off", ENG + "terms/kernel_stress.py",
      "self.k[None] = self.bulk_modulus", "self.k[None] = 1e-6 * self.bulk_modulus",
      ("tests/scenes/test_gravity_flow_kernel.py::test_density_inside_is_held",),
      "the kernel stress's bulk term off (K × 1e-6): nothing holds the volume of the draining "
      "column"),
    F("gravity_kernel_neighbours_never_rebuilt", ENG + "terms/kernel_stress.py",
      "        return self.neighbours.steps_allowed(n, sim.dt)",
      "        if not self.neighbours.built:\n            self.neighbours.rebuild()\n"
      "        return min(n, self.max_steps)",
      ("tests/scenes/test_gravity_flow_kernel.py::test_density_inside_is_held",),
      "the kernel stress's neighbour list built once and never rebuilt: the draining column's "
      "particles keep their neighbours of rest"),
    F("gravity_kernel_moment_floor_dropped", SC + "kernel_material.py",
      'floor = float(keys.get("moment_floor", 0.0))', "floor = 0.0",
      ("tests/scenes/test_gravity_flow_kernel.py::test_the_scenes_mechanisms_reach_the_term",),
      "[kernel_stress] moment_floor not passed to the term (the gravity scene's default 0.1 "
      "lost: finer than 1 mm the run blows up at about 20 % out, too slow for the test)"),
    F("gravity_kernel_density_memory_dropped", SC + "kernel_material.py",
      'memory = bool(keys.get("density_memory", True))', "memory = True",
      ("tests/scenes/test_gravity_flow_kernel.py::test_the_scenes_mechanisms_reach_the_term",),
      "[kernel_stress] density_memory not passed to the term (the gravity scene's pressure-only "
      "bound lost: at 1 mm the column dilates 2.2 % by a quarter out)"),
    # ------------------------------------------------------------------ calibration intervals
    F("interval_noise_not_estimated", "tibpm/analysis/uncertainty.py",
      "    s2 = float(r0 @ r0) / dof\n", "    s2 = 1.0\n",
      ("tests/analysis/test_calibrate_uncertainty.py::"
       "test_95_percent_intervals_cover_mu10_and_eta0_at_their_rate",
       "tests/analysis/test_calibrate_intervals.py::test_time_domain_intervals_cover_eta0_and_mu10"),
      "the covariance's σ² taken as 1 instead of RSS/(n − p): intervals of μ′(10), η₀ far too wide"),
    F("interval_noise_quartered", "tibpm/analysis/uncertainty.py",
      "    s2 = float(r0 @ r0) / dof\n", "    s2 = float(r0 @ r0) / dof / 4\n",
      ("tests/analysis/test_calibrate_uncertainty.py::"
       "test_95_percent_intervals_cover_mu10_and_eta0_at_their_rate",),
      "σ² a quarter of RSS/(n − p): intervals half as wide, coverage and z RMS off"),
    F("interval_band_without_t", "tibpm/analysis/uncertainty.py",
      "return q0, q0 - self.t_factor * sd, q0 + self.t_factor * sd",
      "return q0, q0 - sd, q0 + sd",
      ("tests/scenes/test_prediction_band.py::test_band_is_the_monte_carlo_spread_of_the_calibration",),
      "the linear band of a process prediction without Student's t: 2.07× too narrow"),
    F("time_residuals_absolute", "tibpm/analysis/time_domain.py",
      'return model("maxwell", law(p), t) / y - 1.0', 'return model("maxwell", law(p), t) - y',
      ("tests/analysis/test_calibrate_intervals.py::test_time_domain_intervals_cover_eta0_and_mu10",),
      "calibrate-time's interval residuals absolute (Pa) instead of relative: σ not the noise"),
    F("time_residuals_no_tensile_factor", "tibpm/analysis/time_domain.py",
      'tensile = 2.0 * (1.0 + poisson_ratio) if data.modulus == "E" else 1.0', "tensile = 1.0",
      ("tests/analysis/test_calibrate_intervals.py::test_tensile_data_give_the_shear_law_intervals",),
      "E(t) data's intervals computed with the shear law against E: σ of order 1"),
    F("bootstrap_residuals_not_scaled", "tibpm/analysis/uncertainty.py",
      "return (r - r.mean()) * np.sqrt(r.size / max(r.size - p, 1))", "return r - r.mean()",
      ("tests/analysis/test_calibrate_intervals.py::"
       "test_residual_bootstrap_covers_and_is_as_wide_as_the_covariance",),
      "the residual bootstrap's pool not × sqrt(n/(n − p)): intervals 15 % too narrow"),
    F("master_file_exact_temperatures", "tibpm/cli/calibrate.py",
      "np.diff(temp[order]) > TEMPERATURE_GAP_K", "np.diff(temp[order]) > 0",
      ("tests/analysis/test_calibrate_master.py::test_one_file_master_curve_recovers_the_wlf_shifts",),
      "a temperature column's rows grouped by exact value: each ±0.2 K reading its own sweep"),
    F("calibrate_time_path_drops_factor", "tibpm/cli/calibrate.py",
      "            argv += [option, str(getattr(args, attr))]", "            pass",
      ("tests/analysis/test_calibrate_convention.py::"
       "test_one_relaxation_file_through_both_commands_writes_the_same_bond_law",),
      "calibrate's time-domain path without --factor/--beta: the two commands part"),
    # ------------------------------------------------------------------ the main job's path
    F("probe_zero_length_never_found", ENG + "diagnostics.py",
      "                    if ti.sqrt(dot(d, d)) == 0.0:\n                        "
      "ti.atomic_min(first_bad[None], b)\n            ti.loop_config(serialize=True)",
      "                    if ti.sqrt(dot(d, d)) < 0.0:\n                        "
      "ti.atomic_min(first_bad[None], b)\n            ti.loop_config(serialize=True)",
      ("tests/engine/test_engine_terms.py::test_a_bond_of_zero_length_stops_the_run_naming_it",),
      "the fused stability probe never finds a bond of zero length: the run goes on with an "
      "undefined bond direction"),
    F("probe_group_forces_halved", ENG + "diagnostics.py",
      "g_force[group[p]] += f[p]\n            ti.loop_config(serialize=True)\n            "
      "for k in range(1):",
      "g_force[group[p]] += 0.5 * f[p]\n            ti.loop_config(serialize=True)\n"
      "            for k in range(1):",
      ("tests/scenes/test_rheometer_default_record.py"
       "::test_lowest_and_highest_rows_print_the_page_digits",),
      "the plate forces a sample reads after a stability check (one probe launch) are half "
      "the bond forces: every stress and modulus halves"),
    F("rheometer_default_beta_elastic", SC + "oscillatory_shear.toml",
      'beta_method = "static"', 'beta_method = "elastic"',
      ("tests/scenes/test_rheometer_default_record.py"
       "::test_lowest_and_highest_rows_print_the_page_digits",),
      "the main job divides by the elastic run's β (3.8e-5 below the exact static one): the "
      "printed β and every G/β move off results/rheometer_default.md"),
    # ------------------------------------------------------------------ packing size distributions
    F("size_table_volume_read_as_number", "tibpm/sample/size_distributions.py",
      'p = f / r ** 3 if self.basis == "volume" else f', "p = f",
      ("tests/scenes/test_size_distributions.py::"
       "test_a_size_table_by_volume_gives_its_volume_fractions",),
      "a sieve table's volume fractions taken as number fractions: far too many large particles"),
    F("lognormal_std_as_log_std", "tibpm/sample/size_distributions.py",
      "s2 = math.log1p((self.std / self.mean) ** 2)", "s2 = (self.std / self.mean) ** 2 + 0.05",
      ("tests/scenes/test_size_distributions.py::"
       "test_drawn_radii_have_the_named_mean_and_spread",),
      "the lognormal radii's log-variance off: mean and spread not the named ones"),
]


def copy_tree(dst: Path):
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=shutil.ignore_patterns(
                "__pycache__", "*.pyc", ".pytest_cache"))
        elif src.exists():
            shutil.copy2(src, dst / name)


def apply(fault: Fault, tree: Path):
    path = tree / fault.path
    text = path.read_text()
    count = text.count(fault.old)
    if count != 1:
        raise SystemExit(f"fault {fault.name}: {fault.old!r} occurs {count} times in "
                         f"{fault.path} (expected once): the register is out of date")
    path.write_text(text.replace(fault.old, fault.new))


def run_fault(fault: Fault | None, timeout: float = 900.0, tests=None) -> dict:
    """Apply ``fault`` (None: none) in a fresh copy and run its tests; return the outcome."""
    with tempfile.TemporaryDirectory(prefix="planted_") as tmp:
        tree = Path(tmp)
        copy_tree(tree)
        if fault is not None:
            apply(fault, tree)
        # the slow tests too: a fault named for one must not pass by its skip
        env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONDONTWRITEBYTECODE": "1",
               "TIBPM_SLOW": "1"}
        cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider",
               "-rfE", "--no-header", *(tests or fault.tests)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True,
                                  timeout=timeout)
            out, rc = proc.stdout + proc.stderr, proc.returncode
        except subprocess.TimeoutExpired:
            out, rc = "timeout", -1
        seconds = time.perf_counter() - t0
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", out, re.M)
    return {"rc": rc, "seconds": seconds, "failed": failed, "tail": out[-2000:]}


def outcome(res: dict) -> str:
    if res["rc"] == 1 and res["failed"]:
        return "caught"
    if res["rc"] == 0:
        ran = re.search(r"\b\d+ passed\b", res["tail"])
        return "missed" if ran else "missed (its tests skipped)"
    return f"error (rc {res['rc']})"


def _commit() -> str:
    """The short commit of the checkout the faults were planted in (its working tree)."""
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                         text=True).stdout.strip()
    return out or "unknown"


def markdown(rows, caught: int, total: float) -> str:
    """The results page: what the register is, the command, the table, the time."""
    by_name = {f.name: f for f in FAULTS}
    lines = [
        "# Planted faults: what the tests catch", "",
        "Regenerate (by hand, not in CI; one fault at a time in a temporary copy of the "
        "repository):", "",
        "    python benchmarks/planted_faults.py --markdown results/planted_faults.md", "",
        "Each row is one physically meaningful fault, a one-line patch of one file "
        "(`benchmarks/planted_faults.py --list` says what and why), run against the tests "
        "the register names for it (`pytest -x`): *caught* when one of them fails, with the "
        "first that failed and the seconds the run took (Taichi compilation included, on a "
        f"machine shared with other jobs; the slow tests included, TIBPM_SLOW=1). {caught} of "
        f"{len(rows)} caught; {total / 60:.1f} min in all, at commit {_commit()} (load "
        f"average {os.getloadavg()[0]:.2f} at the end).", "",
        "| fault | file | outcome | caught by | s |", "|---|---|---|---|---|"]
    for name, res, by, sec in rows:
        lines.append(f"| {name} | `{by_name[name].path}` | {res} | `{by}` | {sec:.0f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--list", action="store_true", help="list the register and exit")
    ap.add_argument("--only", action="append", metavar="NAME", help="run only this fault")
    ap.add_argument("--markdown", metavar="PATH", help="also write the table to PATH")
    ap.add_argument("--verbose", action="store_true", help="print pytest's tail per fault")
    args = ap.parse_args(argv)
    names = [f.name for f in FAULTS]
    assert len(set(names)) == len(names), "fault names must be unique"
    if args.list:
        for f in FAULTS:
            print(f"{f.name:45s} {f.path}\n    {f.why}\n    caught by: {', '.join(f.tests)}")
        print(f"{len(FAULTS)} faults")
        return 0
    chosen = FAULTS if not args.only else [f for f in FAULTS if f.name in args.only]
    unknown = set(args.only or ()) - set(names)
    if unknown:
        raise SystemExit(f"unknown fault(s): {', '.join(sorted(unknown))}")
    rows, t_all = [], time.perf_counter()
    for f in chosen:
        res = run_fault(f)
        by = res["failed"][0] if res["failed"] else "-"
        rows.append((f.name, outcome(res), by, res["seconds"]))
        print(f"{f.name:45s} {rows[-1][1]:8s} {res['seconds']:7.1f} s  {by}", flush=True)
        if args.verbose or rows[-1][1] != "caught":
            print(res["tail"][-1200:], flush=True)
    total = time.perf_counter() - t_all
    caught = sum(r[1] == "caught" for r in rows)
    print(f"{caught}/{len(rows)} caught in {total:.0f} s")
    if args.markdown:
        Path(args.markdown).write_text(markdown(rows, caught, total))
    return 0 if caught == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
