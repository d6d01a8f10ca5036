//! HDR images of linear radiance, tone mapping to sRGB PNG, and OpenEXR / PFM
//! input and output (PFM: Debevec's portable float map, bottom row first).

use crate::math::{Real, Rgb};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A linear-radiance image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Radiance per pixel, W·sr⁻¹·m⁻².
    pub pixels: Vec<Rgb>,
}

/// Why an image could not be written or read.
#[derive(Debug, Error)]
pub enum ImageError {
    /// The file could not be read or written (the system's reason is the source).
    #[error("cannot access {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// The encoder or decoder failed, or the file is malformed.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The extension names no format this crate writes.
    #[error("{path}: unknown image extension: use .png, .exr or .pfm")]
    Extension {
        /// The file.
        path: PathBuf,
    },
}

/// Tone mapping: exposure, the sRGB transfer function, clamping to [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneMap {
    /// Exposure in stops: radiance is scaled by 2^exposure (default: 0).
    pub exposure: Real,
}

impl Default for ToneMap {
    fn default() -> Self {
        ToneMap { exposure: 0.0 }
    }
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1].
pub fn srgb_encode(v: Real) -> Real {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

impl HdrImage {
    /// A black image.
    pub fn new(width: u32, height: u32) -> HdrImage {
        HdrImage {
            width,
            height,
            pixels: vec![Rgb::ZERO; width as usize * height as usize],
        }
    }

    /// Pixel (x, y).
    pub fn get(&self, x: u32, y: u32) -> Rgb {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// 8-bit sRGB bytes, RGB interleaved, after `tone`.
    pub fn to_srgb8(&self, tone: &ToneMap) -> Vec<u8> {
        let scale = tone.exposure.exp2();
        self.pixels
            .iter()
            .flat_map(|p| p.0.map(|c| (srgb_encode(c * scale) * 255.0 + 0.5) as u8))
            .collect()
    }

    /// The PFM encoding (little-endian floats, bottom row first).
    pub fn to_pfm(&self) -> Vec<u8> {
        let mut out = format!("PF\n{} {}\n-1.0\n", self.width, self.height).into_bytes();
        for y in (0..self.height).rev() {
            for x in 0..self.width {
                for c in self.get(x, y).0 {
                    out.extend_from_slice(&(c as f32).to_le_bytes());
                }
            }
        }
        out
    }

    /// Checks that `path`'s extension names a format [`HdrImage::save`] writes
    /// (call before long work, so a typo fails at once).
    pub fn check_extension(path: &Path) -> Result<(), ImageError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("png" | "exr" | "pfm") => Ok(()),
            _ => Err(ImageError::Extension {
                path: path.to_path_buf(),
            }),
        }
    }

    /// Writes the image by `path`'s extension: `.png` (tone-mapped sRGB),
    /// `.exr` or `.pfm` (linear radiance), atomically.
    pub fn save(&self, path: &Path, tone: &ToneMap) -> Result<(), ImageError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let fmt_err = |e: image::ImageError| ImageError::Format {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let bytes = match ext.as_deref() {
            Some("png") => {
                let img = image::RgbImage::from_raw(self.width, self.height, self.to_srgb8(tone))
                    .expect("buffer matches the size");
                let mut buf = std::io::Cursor::new(Vec::new());
                img.write_to(&mut buf, image::ImageFormat::Png)
                    .map_err(fmt_err)?;
                buf.into_inner()
            }
            Some("exr") => {
                let data: Vec<f32> = self
                    .pixels
                    .iter()
                    .flat_map(|p| p.0.map(|c| c as f32))
                    .collect();
                let img = image::Rgb32FImage::from_raw(self.width, self.height, data)
                    .expect("buffer matches the size");
                let mut buf = std::io::Cursor::new(Vec::new());
                img.write_to(&mut buf, image::ImageFormat::OpenExr)
                    .map_err(fmt_err)?;
                buf.into_inner()
            }
            Some("pfm") => self.to_pfm(),
            _ => {
                return Err(ImageError::Extension {
                    path: path.to_path_buf(),
                });
            }
        };
        crate::io::write_atomic(path, &bytes).map_err(|source| ImageError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a linear-radiance image: `.exr` or `.pfm`.
    pub fn load(path: &Path) -> Result<HdrImage, ImageError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let bytes = std::fs::read(path).map_err(|source| ImageError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        match ext.as_deref() {
            Some("pfm") => parse_pfm(&bytes).map_err(|message| ImageError::Format {
                path: path.to_path_buf(),
                message,
            }),
            Some("exr") => {
                let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::OpenExr)
                    .map_err(|e| ImageError::Format {
                        path: path.to_path_buf(),
                        message: e.to_string(),
                    })?
                    .to_rgb32f();
                Ok(HdrImage {
                    width: img.width(),
                    height: img.height(),
                    pixels: img
                        .pixels()
                        .map(|p| Rgb::new(p.0[0] as Real, p.0[1] as Real, p.0[2] as Real))
                        .collect(),
                })
            }
            _ => Err(ImageError::Format {
                path: path.to_path_buf(),
                message: "not an HDR image: compare reads .exr or .pfm".to_string(),
            }),
        }
    }
}

/// Parses a colour PFM (`PF`) or grey PFM (`Pf`), either byte order.
pub fn parse_pfm(bytes: &[u8]) -> Result<HdrImage, String> {
    // Three whitespace-separated header tokens after the magic, then one byte.
    let mut pos = 0;
    let mut tokens = Vec::new();
    while tokens.len() < 4 {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if start == pos {
            return Err("PFM header ends early".to_string());
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..pos]).into_owned());
    }
    pos += 1;
    let channels = match tokens[0].as_str() {
        "PF" => 3,
        "Pf" => 1,
        t => return Err(format!("not a PFM file (magic `{t}`, expected PF or Pf)")),
    };
    let w: u32 = tokens[1].parse().map_err(|_| "bad PFM width".to_string())?;
    let h: u32 = tokens[2]
        .parse()
        .map_err(|_| "bad PFM height".to_string())?;
    let scale: f64 = tokens[3].parse().map_err(|_| "bad PFM scale".to_string())?;
    let little = scale < 0.0;
    let n = w as usize * h as usize * channels;
    if bytes.len() < pos + 4 * n {
        return Err(format!(
            "PFM data ends early: {w}×{h}×{channels} floats need {} bytes, {} present",
            4 * n,
            bytes.len().saturating_sub(pos)
        ));
    }
    let mut img = HdrImage::new(w, h);
    for row in 0..h as usize {
        let y = h as usize - 1 - row;
        for x in 0..w as usize {
            let mut c = [0.0; 3];
            for (k, ck) in c.iter_mut().enumerate().take(channels) {
                let o = pos + 4 * ((row * w as usize + x) * channels + k);
                let b = [bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]];
                *ck = if little {
                    f32::from_le_bytes(b)
                } else {
                    f32::from_be_bytes(b)
                } as Real;
            }
            if channels == 1 {
                c = [c[0]; 3];
            }
            img.pixels[y * w as usize + x] = Rgb(c);
        }
    }
    Ok(img)
}
