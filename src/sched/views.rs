//! Disjoint mutable views of the film, one per work unit, by safe split borrows.
//!
//! Cycles gives every tile its own buffer and copies it back; here a unit holds `&mut`
//! slices of exactly its own film rows (`split_at_mut` along every row), so workers write
//! the shared film in place with no copy, no lock and no `unsafe`. The borrow checker then
//! *proves* what the determinism contract needs: no two units can touch the same pixel.

use crate::film::{Film, PixelAccum, Rect};

/// The film pixels of one rectangular work unit: `rows[i]` is film row `rect.y0 + i`,
/// columns `rect.x0..rect.x1`.
pub struct RectView<'f> {
    pub rect: Rect,
    pub rows: Vec<&'f mut [PixelAccum]>,
}

/// Splits `film` into one view per rectangle, in the order of `rects`. The rectangles
/// must partition the film (disjoint, non-empty, inside it, covering every pixel): an
/// error names the first offending rectangle otherwise.
pub fn rect_views<'f>(film: &'f mut Film, rects: &[Rect]) -> crate::Result<Vec<RectView<'f>>> {
    let (w, h) = (film.width, film.height);
    let mut area = 0u64;
    for r in rects {
        if r.x0 >= r.x1 || r.y0 >= r.y1 || r.x1 > w || r.y1 > h {
            return Err(crate::Error::Invalid(format!(
                "work unit {r:?} is empty or outside the {w}x{h} film"
            )));
        }
        area += r.area();
    }
    if area != w as u64 * h as u64 {
        return Err(crate::Error::Invalid(format!(
            "work units cover {area} pixels, the film has {}",
            w as u64 * h as u64
        )));
    }
    // Bucket rectangles by first row; sweep the rows keeping the active set sorted by x0.
    let mut starting: Vec<Vec<usize>> = vec![Vec::new(); h as usize];
    for (i, r) in rects.iter().enumerate() {
        starting[r.y0 as usize].push(i);
    }
    let mut views: Vec<RectView<'f>> = rects
        .iter()
        .map(|&rect| RectView {
            rect,
            rows: Vec::with_capacity(rect.height() as usize),
        })
        .collect();
    let mut active: Vec<usize> = Vec::new();
    for (y, row) in film.pixels.chunks_mut(w as usize).enumerate() {
        let y = y as u32;
        active.retain(|&i| rects[i].y1 > y);
        active.extend_from_slice(&starting[y as usize]);
        active.sort_by_key(|&i| rects[i].x0);
        let mut rest: &'f mut [PixelAccum] = row;
        let mut cursor = 0u32;
        for &i in &active {
            let r = rects[i];
            if r.x0 < cursor {
                return Err(crate::Error::Invalid(format!(
                    "work unit {r:?} overlaps another in row {y}"
                )));
            }
            let (_, tail) = std::mem::take(&mut rest).split_at_mut((r.x0 - cursor) as usize);
            let (seg, tail) = tail.split_at_mut(r.width() as usize);
            views[i].rows.push(seg);
            rest = tail;
            cursor = r.x1;
        }
    }
    Ok(views)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;

    #[test]
    fn views_write_their_own_pixels() {
        let mut film = Film::new(5, 3);
        let rects = [
            Rect::new(0, 0, 2, 3),
            Rect::new(2, 0, 5, 1),
            Rect::new(2, 1, 5, 3),
        ];
        let views = rect_views(&mut film, &rects).unwrap();
        for (i, v) in views.into_iter().enumerate() {
            assert_eq!(v.rows.len() as u32, v.rect.height());
            for row in v.rows {
                assert_eq!(row.len() as u32, rects[i].width());
                for p in row.iter_mut() {
                    p.add(Rgb::splat(i as f32));
                }
            }
        }
        assert_eq!(film.pixel(1, 2).mean()[0], 0.0);
        assert_eq!(film.pixel(4, 0).mean()[0], 1.0);
        assert_eq!(film.pixel(3, 2).mean()[0], 2.0);
        assert!(film.pixels.iter().all(|p| p.count == 1));
    }

    #[test]
    fn overlap_gap_and_outside_are_errors() {
        let mut film = Film::new(4, 2);
        // Areas sum to the film's, but (2, 0) is claimed twice and (3, 1) by nobody.
        let overlap = [Rect::new(0, 0, 3, 2), Rect::new(2, 0, 4, 1)];
        let err = rect_views(&mut film, &overlap).err().unwrap().to_string();
        assert!(err.contains("overlaps"), "{err}");
        assert!(rect_views(&mut film, &[Rect::new(0, 0, 4, 1)]).is_err());
        assert!(rect_views(&mut film, &[Rect::new(0, 0, 5, 2)]).is_err());
    }
}
