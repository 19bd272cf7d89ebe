# Object set 'unseen' of bench.objects.OBJECT_SETS: the 4 held-out DexYCB objects.
name: unseen
