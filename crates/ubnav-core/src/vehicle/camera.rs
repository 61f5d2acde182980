//! Detections from camera images: a [`Camera`] reads the AR tags and the target from its
//! frames (Python's `ubnav.perception` on rendered or real images), and [`WithCamera`] puts
//! what it reads into the readings of any vehicle driver, in place of the driver's own (the
//! simulator's synthetic detections, a MAVLink vehicle's LANDING_TARGET messages).

use super::{Command, DriverError, SensorReadings, TagFix, TruePose, VehicleDriver, VehicleEvent};

/// What the cameras read in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Detections {
    pub tag_fix: Option<TagFix>,
    pub target_in_image: Option<[u16; 2]>,
}

pub trait Camera {
    /// The detections of the frame due at mission time `time` (s): the true pose is known to
    /// a simulator (which renders from it), `readings` are the driver's of this period.
    fn frame(&mut self, time: f64, truth: Option<TruePose>, readings: &SensorReadings) -> Result<Detections, DriverError>;
}

/// A driver whose readings carry `camera`'s detections, read every `1/rate` seconds; between
/// frames the readings carry none.
pub struct WithCamera<'a, D: VehicleDriver> {
    driver: &'a mut D,
    camera: &'a mut dyn Camera,
    period: f64,
    time: f64,
    next_frame: f64,
    frames: usize,
}

impl<'a, D: VehicleDriver> WithCamera<'a, D> {
    /// `rate` (Hz) is validated by the scenario (`perception.*.rate`).
    pub fn new(driver: &'a mut D, camera: &'a mut dyn Camera, rate: f64) -> Self {
        Self { driver, camera, period: 1.0 / rate, time: 0.0, next_frame: 0.0, frames: 0 }
    }

    /// Frames read so far.
    pub fn frames(&self) -> usize {
        self.frames
    }
}

impl<D: VehicleDriver> VehicleDriver for WithCamera<'_, D> {
    fn send(&mut self, command: &Command) -> Result<(), DriverError> {
        self.driver.send(command)
    }

    fn tick(&mut self, dt: f64) -> Result<SensorReadings, DriverError> {
        let mut readings = self.driver.tick(dt)?;
        self.time += dt;
        let seen = if self.time + 1e-9 >= self.next_frame {
            self.next_frame += self.period;
            self.frames += 1;
            self.camera.frame(self.time, self.driver.truth(), &readings)?
        } else {
            Detections::default()
        };
        readings.tag_fix = seen.tag_fix;
        readings.target_in_image = seen.target_in_image;
        Ok(readings)
    }

    fn truth(&self) -> Option<TruePose> {
        self.driver.truth()
    }

    fn event(&self) -> Option<VehicleEvent> {
        self.driver.event()
    }

    fn link_silence(&self) -> Option<f64> {
        self.driver.link_silence()
    }

    fn telemetry_stale(&self) -> bool {
        self.driver.telemetry_stale()
    }

    fn moved_before_start(&self) -> [f64; 2] {
        self.driver.moved_before_start()
    }

    fn dropped_readings(&self) -> usize {
        self.driver.dropped_readings()
    }

    fn land(&mut self) -> Result<(), DriverError> {
        self.driver.land()
    }

    fn change_environment(&mut self, change: &crate::scenario::Change) -> Result<(), DriverError> {
        self.driver.change_environment(change)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::uav::UavModel;
    use crate::scenario::{Scenario, builtin};
    use crate::vehicle::sim::SimVehicle;
    use std::sync::Arc;

    /// Sees tag 7 at the true position on every frame, and notes the frame times.
    struct Seer(Vec<f64>);

    impl Camera for Seer {
        fn frame(&mut self, time: f64, truth: Option<TruePose>, _: &SensorReadings) -> Result<Detections, DriverError> {
            self.0.push(time);
            Ok(Detections { tag_fix: Some(TagFix { tag: 7, position: truth.unwrap().position, pose: None }), target_in_image: None })
        }
    }

    #[test]
    fn frames_come_at_the_camera_rate_and_replace_the_drivers_detections() {
        let sc = Scenario::from_toml(builtin("paper-four-obstacles-tags").unwrap(), "four").unwrap();
        let target = [2.65, -2.33, 0.15];
        let world = Arc::new(UavModel::with_target(&sc, target).unwrap());
        // Hovering right in front of T1's tag: the synthetic camera reads tag 1 every tick.
        let mut sim = SimVehicle::new(&sc, world, [3.0, 1.5, 0.8], 90f64.to_radians(), target, 1);
        assert_eq!(sim.tick(0.01).unwrap().tag_fix.map(|f| f.tag), Some(1));
        let mut seer = Seer(Vec::new());
        let mut driver = WithCamera::new(&mut sim, &mut seer, 20.0);
        let tags: Vec<Option<u32>> = (0..20).map(|_| driver.tick(0.01).unwrap().tag_fix.map(|f| f.tag)).collect();
        // Frames are due at 0, 0.05, 0.10, ... s: read by the first tick at or after each, the
        // ticks ending at 0.01, 0.05, 0.10, 0.15 and 0.20 s.
        assert_eq!(driver.frames(), 5);
        let expected: Vec<Option<u32>> = (0..20).map(|i| [0, 4, 9, 14, 19].contains(&i).then_some(7)).collect();
        assert_eq!(tags, expected);
        let times: Vec<f64> = seer.0.iter().map(|t| (t * 100.0).round() / 100.0).collect();
        assert_eq!(times, [0.01, 0.05, 0.1, 0.15, 0.2]);
    }
}
