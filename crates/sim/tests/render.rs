//! Rendering: depth accuracy, the id mask, determinism, on every backend present.

#![allow(clippy::unwrap_used)]

use marta_sim::config::{Backend, RenderConfig};
use marta_sim::{JointTargets, Renderer, SceneBox, SimConfig, World, object_id};
use rapier3d::math::Vec3;

fn config(res: u32) -> SimConfig {
    let mut c = SimConfig::default();
    c.camera.width = res;
    c.camera.height = res;
    c.world.marta.joint_noise = 0.0;
    c
}

/// Backends that can render here. GL (llvmpipe) must always be one of them; Vulkan is
/// required too when `MARTA_REQUIRE_VULKAN=1` (`make test` installs lavapipe).
fn backends() -> Vec<Backend> {
    let cam = config(64).camera;
    let mut found = Vec::new();
    for b in [Backend::Gl, Backend::Vulkan] {
        match Renderer::new(
            &cam,
            &RenderConfig {
                backend: b,
                ..Default::default()
            },
        ) {
            Ok(r) => {
                eprintln!("{b:?}: {:?}", r.adapter_info());
                found.push(b)
            }
            Err(e) => eprintln!("{b:?} unavailable: {e}"),
        }
    }
    assert!(
        found.contains(&Backend::Gl),
        "the GL backend must work everywhere"
    );
    if std::env::var("MARTA_REQUIRE_VULKAN").as_deref() == Ok("1") {
        assert!(
            found.contains(&Backend::Vulkan),
            "Vulkan (lavapipe) was required"
        );
    }
    found
}

fn renderer(cfg: &SimConfig, b: Backend) -> Renderer {
    Renderer::new(
        &cfg.camera,
        &RenderConfig {
            backend: b,
            ..Default::default()
        },
    )
    .expect("renderer")
}

/// A world whose head was driven toward (yaw, pitch) for 5 steps, and its scene.
fn looking(
    cfg: &marta_sim::SimConfig,
    seed: u64,
    yaw: f32,
    pitch: f32,
) -> (World, Vec<marta_sim::SceneBox>) {
    let mut world = World::new(cfg, seed);
    for _ in 0..5 {
        world.step(JointTargets { yaw, pitch });
    }
    let mut scene = Vec::new();
    world.scene(&mut scene);
    (world, scene)
}

#[test]
fn floor_depth_matches_the_analytic_ray_plane_distance() {
    for b in backends() {
        for res in [64, 256] {
            let cfg = config(res);
            // Look down at the floor in front.
            let (world, scene) = looking(&cfg, 2, 0.3, 0.6);
            let cam = world.info().camera;
            let mut r = renderer(&cfg, b);
            let intr = *r.intrinsics();
            let f = r.render(&scene, &cam).unwrap();
            let mut checked = 0;
            let mut worst = 0.0f32;
            for row in 0..res {
                for col in 0..res {
                    let i = (row * res + col) as usize;
                    if f.ids[i] != object_id::FLOOR {
                        continue;
                    }
                    let dir = cam.rotation * intr.pixel_ray(col, row);
                    // Along the optical axis the ray has unit length, so t is the depth.
                    let t = -cam.translation.z / dir.z;
                    let err = (f.depth[i] - t).abs();
                    worst = worst.max(err);
                    checked += 1;
                }
            }
            assert!(
                checked as u32 > res * res / 4,
                "{b:?} {res}: only {checked} floor pixels"
            );
            assert!(
                worst < 0.005,
                "{b:?} {res}: worst floor depth error {worst} m"
            );
        }
    }
}

#[test]
fn sky_has_infinite_depth_and_no_id() {
    for b in backends() {
        let cfg = config(64);
        let mut world = World::new(&cfg, 2);
        for _ in 0..5 {
            world.step(JointTargets {
                yaw: 0.0,
                pitch: -0.4,
            });
        }
        let mut scene = Vec::new();
        world.scene(&mut scene);
        let mut r = renderer(&cfg, b);
        let f = r.render(&scene, &world.info().camera).unwrap();
        // The top row looks 0.4 + 22.5 degrees up: above the 0.5 m walls.
        assert_eq!(f.ids[0], object_id::NONE);
        assert_eq!(f.depth[0], f32::INFINITY);
    }
}

#[test]
fn pioneer_at_a_known_pose_shows_at_its_projected_pixel() {
    for b in backends() {
        let cfg = config(128);
        let mut world = World::new(&cfg, 3);
        world.step(JointTargets {
            yaw: 0.0,
            pitch: 0.2,
        });
        for (x, y) in [(1.5, 0.0), (1.6, 0.35), (2.0, -0.4)] {
            world.place_pioneer(x, y, 0.7);
            let mut scene = Vec::new();
            world.scene(&mut scene);
            let cam = world.info().camera;
            let mut r = renderer(&cfg, b);
            let intr = *r.intrinsics();
            let f = r.render(&scene, &cam).unwrap();
            // The middle of its top plate.
            let (c, rw, _) = intr.project(&cam, Vec3::new(x, y, 0.2)).expect("in front");
            let i = (rw as usize) * 128 + c as usize;
            assert_eq!(
                f.ids[i],
                object_id::PIONEER,
                "{b:?}: pixel ({c}, {rw}) is {}",
                object_id::name(f.ids[i])
            );
            // And it is red.
            let px = &f.rgb[3 * i..3 * i + 3];
            assert!(px[0] > 2 * px[1].max(px[2]), "{b:?}: colour {px:?}");
        }
    }
}

#[test]
fn the_same_seed_renders_identical_bytes_twice() {
    for b in backends() {
        let cfg = config(64);
        let run = || {
            let mut world = World::new(&cfg, 9);
            let mut r = renderer(&cfg, b);
            let mut scene = Vec::new();
            let mut frames = Vec::new();
            for k in 0..20 {
                world.step(JointTargets {
                    yaw: 0.05 * k as f32,
                    pitch: 0.3,
                });
                world.scene(&mut scene);
                frames.push(r.render(&scene, &world.info().camera).unwrap().clone());
            }
            frames
        };
        let (a, b2) = (run(), run());
        for (fa, fb) in a.iter().zip(&b2) {
            assert_eq!(fa.rgb, fb.rgb);
            assert_eq!(fa.ids, fb.ids);
            assert!(
                fa.depth
                    .iter()
                    .zip(&fb.depth)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
        }
        assert_ne!(a[0].rgb, a[19].rgb, "the view changed as the head turned");
    }
}

#[test]
fn marta_sees_her_own_body_when_looking_down() {
    let cfg = config(64);
    let (world, scene) = looking(&cfg, 1, 0.0, 0.6);
    let mut r = renderer(&cfg, Backend::Gl);
    let f = r.render(&scene, &world.info().camera).unwrap();
    let body = f
        .ids
        .iter()
        .filter(|&&i| i == object_id::MARTA_BODY)
        .count();
    assert!(body > 20, "only {body} body pixels");
}

#[test]
fn too_many_boxes_is_an_error_not_a_panic() {
    let cfg = config(64);
    let mut r = renderer(&cfg, Backend::Gl);
    let b = SceneBox {
        pose: rapier3d::math::Pose::IDENTITY,
        half_extents: Vec3::ONE,
        color: [1.0; 3],
        id: 1,
    };
    let scene = vec![b; marta_sim::render::MAX_BOXES + 1];
    assert!(r.render(&scene, &rapier3d::math::Pose::IDENTITY).is_err());
}

/// The renderer leaves out boxes wholly outside the view; one that reaches into the
/// view by a sliver, at its right edge, must still be drawn, and one just beyond must not.
#[test]
fn a_box_reaching_into_the_edge_of_the_view_is_drawn() {
    for b in backends() {
        let cfg = config(64);
        let mut r = renderer(&cfg, b);
        let cube = |y: f32| SceneBox {
            pose: rapier3d::math::Pose::from_translation(Vec3::new(2.0, y, 0.0)),
            half_extents: Vec3::splat(0.1),
            color: [1.0; 3],
            id: object_id::PIONEER,
        };
        let cols = |f: &marta_sim::Image| -> Vec<usize> {
            (0..f.ids.len())
                .filter(|&i| f.ids[i] == object_id::PIONEER)
                .map(|i| i % 64)
                .collect()
        };
        let eye = rapier3d::math::Pose::IDENTITY;
        let edge = cols(r.render(&[cube(-0.86)], &eye).unwrap());
        assert!(!edge.is_empty(), "{b:?}: the box at the edge was not drawn");
        assert!(edge.iter().all(|&c| c >= 56), "{b:?}: columns {edge:?}");
        let beyond = cols(r.render(&[cube(-1.0)], &eye).unwrap());
        assert!(beyond.is_empty(), "{b:?}: columns {beyond:?}");
    }
}

/// N different worlds (seeds, head poses) rendered in one batch give, frame by frame,
/// the bits that rendering each alone gives; a second, smaller batch reuses the layers.
#[test]
fn a_batch_of_1_3_or_16_scenes_renders_each_as_if_alone() {
    for b in backends() {
        for res in [64, 128, 256] {
            let cfg = config(res);
            let worlds: Vec<(World, Vec<SceneBox>)> = (0..16)
                .map(|k| looking(&cfg, 100 + k, 0.1 * k as f32 - 0.8, 0.05 * (k % 5) as f32))
                .collect();
            let mut alone = renderer(&cfg, b);
            let singles: Vec<marta_sim::Image> = worlds
                .iter()
                .map(|(w, s)| alone.render(s, &w.info().camera).unwrap().clone())
                .collect();
            let mut batched = renderer(&cfg, b);
            for n in [1usize, 16, 3] {
                let scenes: Vec<marta_sim::Scene> = worlds[..n]
                    .iter()
                    .map(|(w, s)| marta_sim::Scene {
                        boxes: s,
                        camera: &w.info().camera,
                    })
                    .collect();
                let mut frames: Vec<marta_sim::Image> =
                    (0..n).map(|_| marta_sim::Image::new(res, res)).collect();
                let mut outs: Vec<marta_sim::ImageMut> =
                    frames.iter_mut().map(|f| f.view_mut()).collect();
                batched.render_batch(&scenes, &mut outs).unwrap();
                for (k, (f, single)) in frames.iter().zip(&singles).enumerate() {
                    let what = format!("{b:?} {res}² batch of {n}, scene {k}");
                    assert!(f.rgb == single.rgb, "{what}: colour differs");
                    assert!(f.ids == single.ids, "{what}: ids differ");
                    assert!(
                        f.depth
                            .iter()
                            .zip(&single.depth)
                            .all(|(x, y)| x.to_bits() == y.to_bits()),
                        "{what}: depth differs"
                    );
                }
            }
            assert_ne!(singles[0].rgb, singles[15].rgb, "the scenes differ");
        }
    }
}

#[test]
fn a_batch_with_more_frames_than_scenes_or_small_frames_is_an_error() {
    let cfg = config(64);
    let mut r = renderer(&cfg, Backend::Gl);
    let (w, s) = looking(&cfg, 1, 0.0, 0.2);
    let scene = marta_sim::Scene {
        boxes: &s,
        camera: &w.info().camera,
    };
    let mut a = marta_sim::Image::new(64, 64);
    let mut small = marta_sim::Image::new(32, 32);
    let mut outs = vec![a.view_mut(), small.view_mut()];
    assert!(r.render_batch(&[scene], &mut outs).is_err());
    assert!(r.render_batch(&[scene, scene], &mut outs).is_err());
}
