name: [unclosed
blocks: {
