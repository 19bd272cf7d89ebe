# Embodiment registered as 'shadow_ur10e' in bench.embodiments.EMBODIMENTS.
name: shadow_ur10e
# Folder holding MuJoCo Menagerie robot folders; exported as MENAGERIE_ROOT when set.
# null: $MENAGERIE_ROOT, then ../shared/menagerie beside the checkout, then a download.
menagerie_root: null
