//! What the display shows: the current game loop's frame, the agent step it belongs to,
//! the weapon fire of the last few loops, and where the battlefield lies in the window.

use std::sync::Arc;

use bevy::math::Vec2;
use bevy::prelude::Resource;

use super::game::{Frame, StepView};
use crate::sim::Side;
use crate::viewer::layout::FieldLayout;

/// How many game loops a weapon's fire stays up.
const FLASH_LOOPS: u32 = 3;

/// A weapon that fired: drawn from attacker to victim for a few loops.
#[derive(Debug, Clone, Copy)]
pub struct Flash {
    pub from: Vec2,
    pub to: Vec2,
    pub from_radius: f32,
    pub to_radius: f32,
    pub side: Side,
    pub age: u32,
}

impl Flash {
    /// 1 when just fired, towards 0 as it ages.
    pub fn fade(&self) -> f32 {
        1.0 - self.age as f32 / FLASH_LOOPS as f32
    }
}

#[derive(Resource)]
pub struct Shown {
    frame: Frame,
    view: Option<Arc<StepView>>,
    /// Bumped whenever `view` changes (the panel redraws its images then).
    view_generation: u64,
    flashes: Vec<Flash>,
    layout: FieldLayout,
}

impl Shown {
    pub(super) fn new(layout: FieldLayout) -> Self {
        Self {
            frame: Frame::default(),
            view: None,
            view_generation: 0,
            flashes: Vec::new(),
            layout,
        }
    }

    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    pub fn view(&self) -> Option<&StepView> {
        self.view.as_deref()
    }

    pub fn view_generation(&self) -> u64 {
        self.view_generation
    }

    pub fn flashes(&self) -> &[Flash] {
        &self.flashes
    }

    pub fn layout(&self) -> FieldLayout {
        self.layout
    }

    pub(super) fn set_layout(&mut self, layout: FieldLayout) {
        self.layout = layout;
    }

    pub(super) fn clear_flashes(&mut self) {
        self.flashes.clear();
    }

    /// Puts `frame` up: its hits become flashes, older ones age.
    pub(super) fn show(&mut self, frame: Frame) {
        if frame.start {
            self.flashes.clear();
        }
        for f in &mut self.flashes {
            f.age += 1;
        }
        self.flashes.retain(|f| f.age < FLASH_LOOPS);
        for hit in &frame.hits {
            let attacker = frame.units.iter().find(|u| u.entity == hit.attacker);
            let victim = frame.units.iter().find(|u| u.entity == hit.victim);
            if let Some(a) = attacker {
                self.flashes.push(Flash {
                    from: a.position,
                    to: hit.victim_position,
                    from_radius: a.radius,
                    to_radius: victim.map_or(0.3, |v| v.radius),
                    side: a.side,
                    age: 0,
                });
            }
        }
        if let Some(view) = &frame.view {
            self.view = Some(view.clone());
            self.view_generation += 1;
        }
        self.frame = frame;
    }
}
