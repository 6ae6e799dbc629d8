//! The referee: classifies a trial from its contacts by the field's definition of a legal
//! return — one bounce on the robot's side, a bat contact, then a landing on the opponent's
//! half (docs/reference.md §4) — and records the paper's success, a hit: a bat contact after
//! which the ball leaves toward the launcher's side, whatever happens after.

use crate::table::{self, Side};
use nalgebra::Vector3;
use serde::Serialize;

/// What the ball touched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// The playing surface, its top edge included.
    Table,
    /// A side face of the table top (not the playing surface).
    TableSide,
    Bat,
    /// The net's mesh, below its top: the ball is caught.
    Net,
    Floor,
    /// The cord along the net's top: the ball is deflected and stays in play.
    NetCord,
    /// A net post: the ball bounces off it and stays in play.
    NetPost,
}

/// A contact event of the trial record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub kind: ContactKind,
    pub t_us: i64,
    pub p: Vector3<f64>,
    /// Ball velocity just before and just after the contact.
    pub v_in: Vector3<f64>,
    pub v_out: Vector3<f64>,
}

/// How a trial ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, PartialOrd, Ord, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Bat contact after the required bounces on the robot's side (one for a served ball, none
    /// for a ball machine shooting straight at the robot), then a landing on the opponent's half.
    LegalReturn,
    /// Hit, but it landed elsewhere (own half, floor), was a volley, or never landed.
    Out,
    /// Hit into the net.
    Net,
    /// Two bounces on the robot's side before any bat contact.
    DoubleBounce,
    /// No bat contact.
    Miss,
}

impl Outcome {
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::LegalReturn => "legal_return",
            Outcome::Out => "out",
            Outcome::Net => "net",
            Outcome::DoubleBounce => "double_bounce",
            Outcome::Miss => "miss",
        }
    }
    /// Whether the ball touched the bat (in whatever direction it left).
    pub fn touched_bat(&self) -> bool {
        matches!(self, Outcome::LegalReturn | Outcome::Out | Outcome::Net)
    }
}

/// The classifier's running state.
#[derive(Clone, Debug, Default)]
pub struct Referee {
    /// Bounces on the robot's half a legal return needs before the bat: 1 for a served ball,
    /// 0 for a ball machine shooting straight at the robot.
    required_bounces: u32,
    bounces_before_hit: u32,
    /// The first bat contact.
    contact: Option<Contact>,
    /// The first bat contact that sent the ball toward the launcher (+y): the paper's hit.
    hit: Option<Contact>,
    landing: Option<Contact>,
    outcome: Option<Outcome>,
}

impl Referee {
    /// The field's rule: one bounce on the robot's half before the bat.
    pub fn new() -> Self {
        Self::with_bounces(1)
    }

    /// A referee whose legal return needs `required_bounces` bounces before the bat.
    pub fn with_bounces(required_bounces: u32) -> Self {
        Self {
            required_bounces,
            ..Self::default()
        }
    }

    /// Feeds one contact; returns the outcome once it is decided.
    pub fn on_contact(&mut self, c: &Contact) -> Option<Outcome> {
        if self.outcome.is_some() {
            return self.outcome;
        }
        // The paper counts hits, "the robot hits the ball back" (Fig. 5c): any bat contact the
        // ball leaves toward the launcher's half, whatever happens after (net, out, a bounce
        // at the robot's feet). The legal return below is the stricter, field's definition.
        if c.kind == ContactKind::Bat && self.hit.is_none() && c.v_out.y > 0.0 {
            self.hit = Some(*c);
        }
        let decided = match (self.contact.is_some(), c.kind) {
            // A return may touch the net assembly (cord or post) on its way over or around it
            // (ITTF Handbook 2.7.1); an incoming ball that does flies on to the robot.
            (_, ContactKind::NetCord | ContactKind::NetPost) => None,
            (false, ContactKind::Table) => match table::side(c.p.y) {
                Side::Robot => {
                    self.bounces_before_hit += 1;
                    (self.bounces_before_hit >= 2).then_some(Outcome::DoubleBounce)
                }
                // An incoming ball that drops on the launcher's own half never reached the robot.
                Side::Opponent => Some(Outcome::Miss),
            },
            (false, ContactKind::Bat) => {
                self.contact = Some(*c);
                None
            }
            (false, ContactKind::Net | ContactKind::Floor | ContactKind::TableSide) => Some(Outcome::Miss),
            (true, ContactKind::Bat) => None, // a second touch of the same swing
            (true, ContactKind::Table) => {
                self.landing = Some(*c);
                let legal = self.bounces_before_hit == self.required_bounces && table::side(c.p.y) == Side::Opponent;
                Some(if legal { Outcome::LegalReturn } else { Outcome::Out })
            }
            (true, ContactKind::Net) => Some(Outcome::Net),
            (true, ContactKind::Floor | ContactKind::TableSide) => {
                self.landing = Some(*c);
                Some(Outcome::Out)
            }
        };
        self.outcome = decided;
        decided
    }

    /// The outcome so far; at the end of a trial an undecided one is a miss (never hit) or
    /// out (hit but never landed).
    pub fn finish(&mut self) -> Outcome {
        *self.outcome.get_or_insert(if self.contact.is_some() {
            Outcome::Out
        } else {
            Outcome::Miss
        })
    }

    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }
    /// The first bat contact, in whatever direction the ball left.
    pub fn bat_contact(&self) -> Option<&Contact> {
        self.contact.as_ref()
    }
    /// The paper's hit: the first bat contact after which the ball left toward the launcher.
    pub fn hit(&self) -> Option<&Contact> {
        self.hit.as_ref()
    }
    pub fn landing(&self) -> Option<&Contact> {
        self.landing.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bat(y: f64, vy_out: f64) -> Contact {
        Contact {
            v_out: Vector3::new(0.0, vy_out, 1.0),
            ..c(ContactKind::Bat, y)
        }
    }

    #[test]
    fn a_hit_is_a_bat_contact_the_ball_leaves_toward_the_launcher() {
        use ContactKind::*;
        let run = |seq: &[Contact]| {
            let mut r = Referee::new();
            seq.iter().for_each(|c| {
                r.on_contact(c);
            });
            (r.finish(), r.hit().map(|c| c.v_out.y))
        };
        let t = |y| c(Table, y);
        // hit back into the net, or out, or a volley: a hit, not a legal return
        assert_eq!(run(&[t(-0.7), bat(-1.5, 3.0), c(Net, 0.0)]), (Outcome::Net, Some(3.0)));
        assert_eq!(run(&[t(-0.7), bat(-1.5, 0.2), t(-0.4)]), (Outcome::Out, Some(0.2)));
        assert_eq!(run(&[bat(-1.2, 2.0), t(0.8)]), (Outcome::Out, Some(2.0)));
        assert_eq!(
            run(&[t(-0.7), bat(-1.5, 3.0), t(0.8)]),
            (Outcome::LegalReturn, Some(3.0))
        );
        // a touch that lets the ball fly on past the robot is not one
        assert_eq!(run(&[t(-0.7), bat(-1.5, -4.0), c(Floor, -2.5)]), (Outcome::Out, None));
        // a second touch of the same swing that sends it back is
        assert_eq!(
            run(&[t(-0.7), bat(-1.5, -0.5), bat(-1.5, 2.5), c(Floor, 1.0)]),
            (Outcome::Out, Some(2.5))
        );
        assert_eq!(run(&[t(-0.7), t(-1.2)]), (Outcome::DoubleBounce, None));
    }

    #[test]
    fn a_direct_shot_is_returned_legally_without_a_bounce() {
        use ContactKind::*;
        let run = |seq: &[Contact]| {
            let mut r = Referee::with_bounces(0);
            seq.iter().for_each(|c| {
                r.on_contact(c);
            });
            r.finish()
        };
        assert_eq!(run(&[bat(-1.5, 3.0), c(Table, 0.8)]), Outcome::LegalReturn);
        assert_eq!(run(&[c(Table, -0.7), bat(-1.5, 3.0), c(Table, 0.8)]), Outcome::Out);
        assert_eq!(run(&[bat(-1.5, 3.0), c(Table, -0.4)]), Outcome::Out);
        assert_eq!(run(&[c(Floor, -2.5)]), Outcome::Miss);
    }

    fn c(kind: ContactKind, y: f64) -> Contact {
        Contact {
            kind,
            t_us: 0,
            p: Vector3::new(0.0, y, 0.0),
            v_in: Vector3::zeros(),
            v_out: Vector3::zeros(),
        }
    }

    #[test]
    fn the_legal_return_and_its_failures() {
        let run = |seq: &[(ContactKind, f64)]| {
            let mut r = Referee::new();
            for &(k, y) in seq {
                r.on_contact(&c(k, y));
            }
            r.finish()
        };
        use ContactKind::*;
        assert_eq!(run(&[(Table, -0.7), (Bat, -1.5), (Table, 0.8)]), Outcome::LegalReturn);
        assert_eq!(run(&[(Table, -0.7), (Bat, -1.5), (Table, -0.3)]), Outcome::Out);
        assert_eq!(run(&[(Table, -0.7), (Bat, -1.5), (Floor, 2.0)]), Outcome::Out);
        assert_eq!(run(&[(Table, -0.7), (Bat, -1.5), (Net, 0.0)]), Outcome::Net);
        // a return that clips the net's top cord and lands on the far half is legal
        assert_eq!(
            run(&[(Table, -0.7), (Bat, -1.5), (NetCord, 0.0), (Table, 0.4)]),
            Outcome::LegalReturn
        );
        // so is one that glances off a net post (around the net assembly), and an incoming
        // ball that touched a post flies on: nothing is decided by the post
        assert_eq!(
            run(&[(Table, -0.7), (Bat, -1.5), (NetPost, 0.0), (Table, 0.4)]),
            Outcome::LegalReturn
        );
        assert_eq!(
            run(&[(NetPost, 0.0), (Table, -0.7), (Bat, -1.5), (Table, 0.8)]),
            Outcome::LegalReturn
        );
        let mut r = Referee::new();
        assert_eq!(
            [(Table, -0.7), (Bat, -1.5), (NetPost, 0.0)].map(|(k, y)| r.on_contact(&c(k, y))),
            [None; 3]
        );
        assert_eq!(r.finish(), Outcome::Out, "hit, then never landed");
        assert_eq!(run(&[(Table, -0.7), (Table, -1.2)]), Outcome::DoubleBounce);
        assert_eq!(run(&[(Table, -0.7), (Floor, -2.0)]), Outcome::Miss);
        assert_eq!(run(&[(Table, -0.7)]), Outcome::Miss);
        // a volley (no bounce before the hit) is not a legal return even if it lands well
        assert_eq!(run(&[(Bat, -1.2), (Table, 0.8)]), Outcome::Out);
        // later contacts do not change a decided outcome
        assert_eq!(
            run(&[(Table, -0.7), (Bat, -1.5), (Table, 0.8), (Floor, 2.0)]),
            Outcome::LegalReturn
        );
    }
}
