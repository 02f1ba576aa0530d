//! GIF
