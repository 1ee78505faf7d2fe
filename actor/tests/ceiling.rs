//! The ceiling search (`grasp_actor::ceiling`): it searches exactly the
//! final evaluation's draws, a verdict replays from its own line, and the
//! slices cut the draws without losing or doubling one.

mod common;

use grasp_actor::ceiling::slices::{slices, summary};
use grasp_actor::ceiling::{picks, schedule_of_try, search, DrawVerdict, NamedPolicy, Picker};
use grasp_actor::env::Environment;
use grasp_actor::policy::ScriptedPolicy;
use grasp_protocol::config::Config;
use grasp_protocol::evaluation::EvaluationRequest;

fn robust() -> Config {
    Config::load(&common::repo().join("assets/config/robust.toml")).expect("robust.toml loads")
}

/// The first `n` draws of robust.toml's final evaluation, `tries` searched schedules each.
fn verdicts(config: &mut Config, n: u64, tries: u32) -> (EvaluationRequest, Vec<DrawVerdict>) {
    config.ceiling.as_mut().expect("robust.toml has [ceiling]").tries_per_draw = tries;
    let mut request = EvaluationRequest::final_evaluation(&config.training);
    request.episodes = n;
    let none = || Ok((Vec::<NamedPolicy>::new(), None));
    let verdicts = search(config, &request, 2, &none).expect("the search runs");
    (request, verdicts)
}

#[test]
fn the_search_runs_the_final_evaluations_draws_and_a_searched_pick_replays() {
    let mut config = robust();
    let (request, verdicts) = verdicts(&mut config, 6, 3);
    let final_eval = EvaluationRequest::final_evaluation(&config.training);
    assert_eq!(final_eval.episodes, config.training.final_eval_episodes);
    for (i, v) in verdicts.iter().enumerate() {
        assert_eq!(v.episode, i as u64, "in order");
        assert_eq!(v.seed, final_eval.episode_seed(i as u64), "draw {i} is the final evaluation's");
        assert_eq!(v.seed, request.episode_seed(i as u64));
        assert!(v.episodes_run >= 1 && v.episodes_run <= 1 + 3, "{v:?}");
    }
    // Every verdict replays: the scripted controller, or the schedule that
    // picked it, picks the same draw again; a draw nothing picked stays unpicked
    // by every schedule tried.
    let mut env = Environment::new(&config).unwrap();
    let period = config.physics.control_period_s;
    let ceiling = config.ceiling.clone().unwrap();
    for v in &verdicts {
        match &v.picked_by {
            Some(Picker::Scripted) => {
                assert!(picks(&mut env, &mut ScriptedPolicy::new(&config.scripted, period), v.seed))
            }
            Some(Picker::Search { try_index, schedule }) => {
                assert_eq!(
                    *schedule,
                    schedule_of_try(&ceiling, v.seed, *try_index),
                    "the schedule comes from the seed"
                );
                let mut p = ScriptedPolicy::with_turn_delay(&schedule.scripted, period, schedule.turn_delay_s);
                assert!(picks(&mut env, &mut p, v.seed), "{v:?}");
            }
            Some(Picker::Policy { .. }) => panic!("no policy was given: {v:?}"),
            None => {
                for t in 0..3 {
                    let s = schedule_of_try(&ceiling, v.seed, t);
                    let mut p = ScriptedPolicy::with_turn_delay(&s.scripted, period, s.turn_delay_s);
                    assert!(!picks(&mut env, &mut p, v.seed), "try {t} picks {v:?}");
                }
            }
        }
        assert_eq!(v.judged, None, "nothing judged");
    }
}

#[test]
fn the_slices_hold_every_draw_once_per_drawn_range() {
    let mut config = robust();
    let (_, verdicts) = verdicts(&mut config, 8, 0);
    let rows = slices(&config, &verdicts);
    let s = summary(&verdicts);
    assert_eq!(s.draws, 8);
    assert_eq!(s.by_search, 0, "no tries, no searched picks");
    assert_eq!(s.pickable, s.by_scripted);
    let mut parameters: Vec<&str> = rows.iter().map(|r| r.parameter.as_str()).collect();
    parameters.dedup();
    assert!(parameters.contains(&"end_effector_friction") && parameters.contains(&"path_direction"), "{parameters:?}");
    for p in parameters {
        let of: Vec<_> = rows.iter().filter(|r| r.parameter == p).collect();
        assert_eq!(of.iter().map(|r| r.draws).sum::<u64>(), 8, "{p}: every draw in exactly one slice: {of:?}");
        assert_eq!(of.iter().map(|r| r.pickable).sum::<u64>(), s.pickable, "{p}");
        if p != "path_direction" {
            assert_eq!(of.len(), 4, "{p}: four quarters");
        }
    }
}
