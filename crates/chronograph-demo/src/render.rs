//! Frames of the demo benchmark: one small PNG per graph state, drawn from the state itself.
//! Objects are labelled boxes at their centres, sized by their extent and depth; parts are
//! markers; an open container is drawn open, a running appliance lit. Nearer things are drawn
//! over farther ones. Pure: the same state gives the same bytes.

use super::camera::{HEIGHT, WIDTH};
use super::world::Look;
use chronograph_core::domain::{NodeKind, State};
use image::{ImageEncoder, Rgb, RgbImage};

fn fill(img: &mut RgbImage, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
    let (w, h) = (i64::from(WIDTH), i64::from(HEIGHT));
    for y in y0.max(0)..y1.min(h) {
        for x in x0.max(0)..x1.min(w) {
            img.put_pixel(x as u32, y as u32, c);
        }
    }
}

fn outline(img: &mut RgbImage, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
    fill(img, x0, y0, x1, y0 + 1, c);
    fill(img, x0, y1 - 1, x1, y1, c);
    fill(img, x0, y0, x0 + 1, y1, c);
    fill(img, x1 - 1, y0, x1, y1, c);
}

fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, c: Rgb<u8>) {
    let mut cx = x;
    for ch in s.chars() {
        if let Some(glyph) = font8x8::legacy::BASIC_LEGACY.get(ch as usize) {
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        fill(
                            img,
                            cx + col,
                            y + row as i64,
                            cx + col + 1,
                            y + row as i64 + 1,
                            c,
                        );
                    }
                }
            }
        }
        cx += 7;
    }
}

fn colour(look: Look, state: &str) -> Rgb<u8> {
    let lit = matches!(state, "on" | "running" | "heating");
    let open = matches!(state, "open" | "pulled out");
    match look {
        _ if lit => Rgb([240, 170, 40]),
        Look::Drawer | Look::Cabinet => {
            if open {
                Rgb([196, 150, 105])
            } else {
                Rgb([150, 105, 70])
            }
        }
        Look::Fridge => Rgb([205, 215, 225]),
        Look::Microwave | Look::Oven => Rgb([90, 95, 105]),
        Look::Burner => Rgb([60, 60, 60]),
        Look::Lamp => Rgb([120, 130, 90]),
        Look::Faucet => Rgb([170, 180, 190]),
        Look::Kettle => Rgb([180, 60, 50]),
        Look::Thing => Rgb([70, 120, 190]),
        Look::Surface => Rgb([210, 200, 180]),
        _ if open => Rgb([250, 250, 250]),
        _ => Rgb([30, 30, 30]),
    }
}

/// The PNG of one graph state; `looks` gives the look of each node name.
pub fn frame(state: &State, looks: &[(String, Look)]) -> Vec<u8> {
    let mut img = RgbImage::new(WIDTH, HEIGHT);
    let (w, h) = (f64::from(WIDTH), f64::from(HEIGHT));
    // Wall and floor.
    fill(
        &mut img,
        0,
        0,
        i64::from(WIDTH),
        i64::from(HEIGHT) * 11 / 20,
        Rgb([228, 224, 214]),
    );
    fill(
        &mut img,
        0,
        i64::from(HEIGHT) * 11 / 20,
        i64::from(WIDTH),
        i64::from(HEIGHT),
        Rgb([176, 168, 156]),
    );
    let look_of = |name: &str| {
        looks
            .iter()
            .find(|(n, _)| n == name)
            .map_or_else(|| Look::of_name(name), |(_, l)| *l)
    };
    let mut order: Vec<usize> = (0..state.nodes.len()).collect();
    // Far to near; parts after objects at the same depth.
    order.sort_by(|&a, &b| {
        let za = state.nodes[a].center.map_or(0.0, |c| c[2]);
        let zb = state.nodes[b].center.map_or(0.0, |c| c[2]);
        zb.total_cmp(&za).then(a.cmp(&b))
    });
    let mut labels = Vec::new();
    for &i in &order {
        let n = &state.nodes[i];
        let Some(c) = n.center else { continue };
        let look = look_of(&n.name);
        let half = look.half_extents();
        let z = c[2].max(0.2);
        let (cx, cy) = (c[0] * w, c[1] * h);
        let col = colour(look, &n.state);
        if n.kind == Some(NodeKind::Part) {
            let r = (4.0 / z).clamp(2.0, 5.0);
            let (x0, y0) = ((cx - r) as i64, (cy - r) as i64);
            let (x1, y1) = ((cx + r) as i64 + 1, (cy + r) as i64 + 1);
            fill(&mut img, x0, y0, x1, y1, col);
            outline(
                &mut img,
                x0 - 1,
                y0 - 1,
                x1 + 1,
                y1 + 1,
                Rgb([255, 255, 255]),
            );
        } else {
            let hw = (half[0] / z * w).max(3.0);
            let hh = (half[1] / z * w).max(3.0);
            let (x0, y0) = ((cx - hw) as i64, (cy - hh) as i64);
            let (x1, y1) = ((cx + hw) as i64, (cy + hh) as i64);
            fill(&mut img, x0, y0, x1, y1, col);
            outline(&mut img, x0, y0, x1, y1, Rgb([40, 40, 40]));
            if look != Look::Surface {
                labels.push((x0, y0, n.name.clone()));
            }
        }
    }
    for (x, y, name) in labels {
        let y = (y - 9).max(0);
        let len = name.chars().count() as i64 * 7;
        fill(&mut img, x, y, x + len + 1, y + 9, Rgb([255, 255, 255]));
        text(&mut img, x + 1, y + 1, &name, Rgb([20, 20, 20]));
    }
    let mut out = Vec::new();
    let encoder = image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Adaptive,
    );
    // Writing to a Vec cannot fail for a well-formed RGB buffer.
    encoder
        .write_image(img.as_raw(), WIDTH, HEIGHT, image::ExtendedColorType::Rgb8)
        .unwrap_or_default();
    out
}
