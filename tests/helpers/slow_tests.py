"""The suite's slowest tests, a fixed list (never timed at run time, so that ``./dev test
--quick`` selects the same tests on every machine): ``tests/fixtures/markers.py`` marks them
``slow`` and orders the collection by these seconds, longest first."""

from __future__ import annotations

# Test functions (by file, without parameters) with the seconds their longest run took (setup,
# call and teardown, from ``--durations``) under ``./dev test`` on the 2-core machine at a load of
# 8-20 (shared; idle, about half). 10 s or more is slow: ``./dev test --quick`` leaves them out.
# The figures also order the collection (longest first); a test not listed counts 1 s.
SLOW_BY_FILE: dict[str, dict[str, float]] = {
    "examples/impb-mujoco-pusher/tests/test_pusher.py": {
        "test_the_paper_s_learners_conform_in_it": 27,
    },
    "examples/impb-mujoco-pusher/tests/test_pusher_live.py": {
        "test_a_short_experiment_in_the_pusher_runs_on_a_real_worker": 23,
        "test_impb_run_runs_the_world_from_the_command_line": 11,
    },
    "examples/impb-mujoco-pusher/tests/test_pusher_view.py": {
        "test_the_view_draws_the_records_paths_to_the_end": 19,
    },
    "tests/examples/test_random_goal_live.py": {
        "test_an_experiment_of_the_example_and_a_core_learner_runs_on_a_real_worker": 12,
    },
    "tests/reliability/test_reap_race.py": {
        "test_two_servers_reaping_and_claiming_never_double_lease_or_lose_a_run": 24,
    },
    "tests/reliability/test_resume_server.py": {
        "test_a_stored_checkpoint_that_no_longer_verifies_means_starting_over": 31,
        "test_a_stored_state_that_does_not_verify_means_replaying_the_kept_log": 31,
        "test_killed_three_times_and_resumed_by_other_workers_is_the_uninterrupted_run": 100,
    },
    "tests/reliability/test_serve_workers.py": {
        "test_a_killed_local_worker_is_reaped_its_run_requeued_and_it_is_replaced": 25,
        "test_a_local_worker_that_keeps_dying_is_given_up_after_the_bound": 16,
        "test_local_workers_end_when_the_server_is_sigkilled": 39,
        "test_local_workers_get_a_worker_token_and_the_link_a_one_time_code": 14,
    },
    "tests/reliability/test_server_faults.py": {
        "test_full_disk_answers_507_serves_reads_and_recovers": 26,
        "test_server_sigkilled_mid_sweep_and_restarted_loses_nothing": 41,
    },
    "tests/reliability/test_token_revocation.py": {
        "test_a_token_revoked_on_one_server_is_refused_by_the_other_within_a_second": 26,
        "test_impb_token_revoke_reaches_a_running_server_within_a_second": 17,
    },
    "tests/reliability/test_upload_faults.py": {
        "test_failed_uploads_are_kept_and_delivered_later_in_order": 24,
    },
    "tests/reliability/test_worker_faults.py": {
        "test_paused_worker_past_its_lease_never_overwrites_the_new_attempt": 25,
        "test_sigkilled_worker_run_is_finished_by_another_identically": 30,
    },
    "tests/security/test_auth_gate.py": {
        "test_60_mb_bodies_without_a_token_are_answered_without_buffering": 15,
    },
    "tests/security/test_schemathesis.py": {
        "test_api_conforms_to_its_openapi_document": 123,
    },
    "tests/server/test_e2e.py": {
        "test_cancelled_run_stops_its_worker_and_sigterm_gives_runs_back": 10,
        "test_lease_expires_when_a_worker_dies": 15,
        "test_sweep_runs_to_completion_and_matches_direct_runs": 28,
    },
    "tests/server/test_no_engine_in_server.py": {
        "test_every_page_and_view_of_every_worlds_runs_answers": 21,
    },
    "tests/server/test_plugin_workers.py": {
        "test_workers_claim_only_what_they_have_and_the_run_left_says_why": 10,
    },
    "tests/slurm/test_slurm.py": {
        "test_a_4x2_experiment_runs_to_completion_on_the_cluster": 27,
        "test_a_run_preempted_through_slurm_resumes_on_another_task_bit_for_bit": 50,
    },
    "tests/test_hypothesis_profiles.py": {
        "test_ci_draws_the_same_examples_every_run": 29,
        "test_ci_draws_the_same_examples_in_every_xdist_worker": 45,
    },
    "tests/test_layout.py": {
        "test_server_and_dashboard_import_no_learner_code": 11,
    },
    "tests/test_markers.py": {
        "test_the_marks_follow_from_the_place_and_the_fixtures": 20,
        "test_the_quick_selection_leaves_out_all_four_marks": 21,
    },
    "tests/webui/test_browser.py": {
        "test_bad_values_show_their_errors": 19,
        "test_launch_sweep_and_follow_it": 58,
    },
    "tests/webui/test_claims_section.py": {
        "test_the_claims_section_shows_the_verdicts_per_impb_cell": 17,
    },
    "tests/webui/test_csp.py": {
        "test_the_api_docs_pages_draw_under_the_policy": 20,
    },
    "tests/webui/test_live.py": {
        "test_api_docs_render_from_vendored_files": 29,
        "test_fresh_home_page_says_what_to_do": 25,
        "test_learning_curves_log_x_spread_and_bars": 18,
        "test_live_curves_grow_while_the_run_runs": 21,
        "test_the_pages_work_under_a_strict_script_policy": 27,
    },
    "tests/webui/test_readme_walkthrough.py": {
        "test_the_readme_walkthrough": 200,
    },
    "tests/webui/test_run_list_browser.py": {
        "test_columns_names_bulk_actions_views_and_a_phone": 45,
    },
    "tests/webui/test_theme_browser.py": {
        "test_dark_mode_follows_the_system_and_the_switch_charts_included": 25,
        "test_the_grid_tables_global_column_in_view_with_the_spaces_labels": 25,
    },
    "tests/webui/test_sweep_pages.py": {
        "test_compare_experiments_by_cell_every_space_and_welch": 20,
        "test_compare_two_runs_of_the_grid": 17,
        "test_launch_a_grid_from_the_form_and_read_it_by_cell": 69,
        "test_parallel_coordinates_of_the_grid_brush_the_table": 21,
        "test_run_list_sorts_searches_tags_and_deletes": 21,
    },
    "tests/worker/cli/test_cli.py": {
        "test_reproduce_at_a_tiny_size": 25,
    },
    "tests/worker/evaluation/test_eval_curves.py": {
        "test_incremental_equals_brute_force": 14,
    },
    "tests/worker/experiment/test_resume_local.py": {
        "test_a_checkpoint_that_does_not_verify_means_starting_over": 24,
        "test_ctrl_c_or_sigterm_checkpoints_where_the_run_stops": 26,
        "test_killed_three_times_and_resumed_is_the_uninterrupted_run": 37,
        "test_resume_of_a_complete_run_is_refused": 11,
    },
    "tests/worker/learners/test_algorithms.py": {
        "test_memory_reaches_every_space_but_the_drawing": 68,
    },
    "tests/worker/learners/test_compact_storage.py": {
        "test_narrow_group_types_answer_as_int64": 12,
    },
    "tests/worker/learners/test_kd_search.py": {
        "test_tree_query_is_scipy_query_bit_for_bit": 20,
    },
    "tests/worker/numerics/test_elementary.py": {
        "test_compiled_kernels_hold_no_fused_multiply_add": 78,
    },
    "tests/worker/remote/test_lab.py": {
        "test_sweep_command_here": 31,
        "test_sweep_command_here_one_at_a_time": 15,
        "test_sweep_command_on_a_server": 28,
    },
    "tests/worker/test_cross_cpu.py": {
        "test_every_setting_changed_what_it_should": 419,
    },
}
SLOW = {f"{path}::{name}": s for path, tests in SLOW_BY_FILE.items() for name, s in tests.items()}
UNLISTED_SECONDS = 1.0
