//! The one binary buffer of a `.glb` and the accessors into it.

use gltf::json;
use json::accessor::{ComponentType, GenericComponentType, Type};
use json::validation::Checked::Valid;
use json::validation::USize64;

pub struct Builder {
    pub root: json::Root,
    bin: Vec<u8>,
}

/// Little-endian bytes of a slice of plain numbers.
trait Le: Copy {
    const COMPONENT: ComponentType;
    fn put(self, out: &mut Vec<u8>);
}

impl Le for f32 {
    const COMPONENT: ComponentType = ComponentType::F32;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl Le for u16 {
    const COMPONENT: ComponentType = ComponentType::U16;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl Le for u32 {
    const COMPONENT: ComponentType = ComponentType::U32;
    fn put(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Component-wise bounds of `N`-vectors, as accessor `min`/`max` want them.
fn bounds<const N: usize>(items: &[[f32; N]]) -> (json::Value, json::Value) {
    let mut lo = [f32::INFINITY; N];
    let mut hi = [f32::NEG_INFINITY; N];
    for v in items {
        for k in 0..N {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    (
        json::Value::from(lo.to_vec()),
        json::Value::from(hi.to_vec()),
    )
}

impl Builder {
    pub fn new() -> Builder {
        Builder {
            root: json::Root::default(),
            bin: Vec::new(),
        }
    }

    /// A buffer view over `items`, 4-byte aligned as accessors require.
    fn view<T: Le, const N: usize>(
        &mut self,
        items: &[[T; N]],
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.reserve(std::mem::size_of_val(items));
        for v in items {
            for c in v {
                c.put(&mut self.bin);
            }
        }
        let length = self.bin.len() - offset;
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64(length as u64),
            byte_offset: Some(USize64(offset as u64)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        })
    }

    fn accessor<T: Le, const N: usize>(
        &mut self,
        items: &[[T; N]],
        type_: Type,
        target: Option<json::buffer::Target>,
        bounds: Option<(json::Value, json::Value)>,
    ) -> json::Index<json::Accessor> {
        let view = self.view(items, target);
        let (min, max) = match bounds {
            Some((lo, hi)) => (Some(lo), Some(hi)),
            None => (None, None),
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64(items.len() as u64),
            component_type: Valid(GenericComponentType(T::COMPONENT)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// POSITION (with the bounds glTF requires) or NORMAL.
    pub fn vec3_attribute(
        &mut self,
        items: &[[f32; 3]],
        with_bounds: bool,
    ) -> json::Index<json::Accessor> {
        let b = with_bounds.then(|| bounds(items));
        self.accessor(
            items,
            Type::Vec3,
            Some(json::buffer::Target::ArrayBuffer),
            b,
        )
    }

    pub fn joints_attribute(&mut self, items: &[[u16; 4]]) -> json::Index<json::Accessor> {
        self.accessor(
            items,
            Type::Vec4,
            Some(json::buffer::Target::ArrayBuffer),
            None,
        )
    }

    pub fn weights_attribute(&mut self, items: &[[f32; 4]]) -> json::Index<json::Accessor> {
        self.accessor(
            items,
            Type::Vec4,
            Some(json::buffer::Target::ArrayBuffer),
            None,
        )
    }

    /// Triangle indices, 16-bit when they fit.
    pub fn indices(&mut self, indices: &[u32]) -> json::Index<json::Accessor> {
        let target = Some(json::buffer::Target::ElementArrayBuffer);
        if indices.iter().all(|&i| i <= u32::from(u16::MAX)) {
            let small: Vec<[u16; 1]> = indices.iter().map(|&i| [i as u16]).collect();
            self.accessor(&small, Type::Scalar, target, None)
        } else {
            let wide: Vec<[u32; 1]> = indices.iter().map(|&i| [i]).collect();
            self.accessor(&wide, Type::Scalar, target, None)
        }
    }

    pub fn matrices(&mut self, items: &[[f32; 16]]) -> json::Index<json::Accessor> {
        self.accessor(items, Type::Mat4, None, None)
    }

    /// Key times, seconds (animation inputs need their bounds).
    pub fn times(&mut self, times: &[f32]) -> json::Index<json::Accessor> {
        let items: Vec<[f32; 1]> = times.iter().map(|t| [*t]).collect();
        let b = bounds(&items);
        self.accessor(&items, Type::Scalar, None, Some(b))
    }

    pub fn vec3_output(&mut self, items: &[[f32; 3]]) -> json::Index<json::Accessor> {
        self.accessor(items, Type::Vec3, None, None)
    }

    pub fn vec4_output(&mut self, items: &[[f32; 4]]) -> json::Index<json::Accessor> {
        self.accessor(items, Type::Vec4, None, None)
    }

    /// The GLB container: the JSON chunk and the binary chunk.
    pub fn finish(mut self) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.root.buffers = vec![json::Buffer {
            byte_length: USize64(self.bin.len() as u64),
            name: None,
            uri: None,
            extensions: None,
            extras: Default::default(),
        }];
        let json = self.root.to_vec().expect("the glTF JSON serialises");
        let glb = gltf::binary::Glb {
            header: gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                // `to_vec` writes the real length.
                length: 0,
            },
            json: std::borrow::Cow::Owned(json),
            bin: Some(std::borrow::Cow::Owned(self.bin)),
        };
        glb.to_vec().expect("writing a GLB into memory cannot fail")
    }
}
