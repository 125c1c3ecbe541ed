//! The words of the demo benchmark: the verbs, the part, object and state names its templates
//! quote, and the movable things a household can hold.

/// Every verb the demo uses.
pub const VERBS: &[&str] = &[
    "pull",
    "push",
    "open",
    "close",
    "press",
    "turn",
    "lift",
    "push down",
    "pick up",
    "grasp",
    "place",
];

/// Parts the vocabulary knows, including ones a household may lack (distractors).
pub const PART_VOCAB: &[&str] = &[
    "top drawer handle",
    "middle drawer handle",
    "bottom drawer handle",
    "left cabinet door",
    "right cabinet door",
    "fridge door",
    "microwave door",
    "microwave button",
    "oven door",
    "oven knob",
    "front burner dial",
    "back burner dial",
    "lamp switch",
    "faucet lever",
    "kettle lid",
];

/// Objects the vocabulary knows.
pub const OBJECT_VOCAB: &[&str] = &[
    "top drawer",
    "middle drawer",
    "bottom drawer",
    "left cabinet",
    "right cabinet",
    "fridge",
    "microwave",
    "oven",
    "front burner",
    "back burner",
    "desk lamp",
    "faucet",
    "kettle",
    "counter",
    "table",
    "shelf",
    "cup",
    "mug",
    "bowl",
    "plate",
    "toy car",
    "water bottle",
    "spoon",
    "jar",
    "sponge",
    "apple",
];

/// Semantic states the vocabulary knows (location states are built from holder names).
pub const STATE_VOCAB: &[&str] = &[
    "open",
    "closed",
    "off",
    "on",
    "running",
    "heating",
    "pushed in",
    "pulled out",
    "down",
    "up",
    "released",
    "held",
    "static",
];

pub(super) const THINGS: &[&str] = &[
    "cup",
    "mug",
    "bowl",
    "plate",
    "toy car",
    "water bottle",
    "spoon",
    "jar",
    "sponge",
    "apple",
];
